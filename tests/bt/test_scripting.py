"""BT.CPP's scripting language: grammar, values and errors as BT.CPP 4.10's parser and Any give them."""

from __future__ import annotations

import math
import re

import pytest

from orchestrator.bt import Blackboard, Script, ScriptEnv, ScriptError


def run(text: str, board: dict | None = None, enums: dict | None = None):
    bb = Blackboard(board or {})
    env = ScriptEnv(bb, enums)
    return Script(text).run(env), bb, env


@pytest.mark.parametrize(
    "text, value",
    [
        ("1 + 2 * 3", 7.0),
        ("(1 + 2) * 3", 9.0),
        ("10 - 4 - 3", 3.0),
        ("-2 * 3", -6.0),
        ("7 / 2", 3.5),
        ("0x10 + 1", 17.0),
        ("1.5e2", 150.0),
        ("6 & 3 | 8", 10.0),
        ("5 ^ 1", 4.0),
        ("~0", -1.0),
        ("!0", 1.0),
        ("1 < 2 < 3", 1.0),
        ("3 > 2 > 2", 0.0),
        ("1 == 1.00000001", 1.0),
        ("true && false || true", 1.0),
        ("1 > 2 ? 'a' : 'b'", "b"),
        ("0 ? 1 : 0 ? 2 : 3", 3.0),
        ("'ab' + 'cd'", "abcd"),
        ("'n=' .. 4 .. ';'", "n=4;"),
        ("'abc' < 'abd'", 1.0),
        ("'3' == 3", 1.0),
        ("a := 1; b := a + 1; b", 2.0),
        ("a := 1 b := 2 a + b", 3.0),
        ("1/0", math.inf),
    ],
)
def test_expressions_evaluate_as_btcpp(text, value):
    assert run(text)[0] == value


def test_assignments_create_update_and_keep_the_entry_type():
    _, bb, env = run("count := 0; count += 2; count *= 3; name := 'x'; name += 'y'")
    assert bb["count"] == 6 and isinstance(bb["count"], int) and bb["name"] == "xy"
    assert env.writes == 5 and bb.sequence_id("count") == 3
    _, bb, _ = run("flag = 1", {"flag": False})
    assert bb["flag"] is True
    _, bb, _ = run("speed = '2.5'", {"speed": 1.0})
    assert bb["speed"] == 2.5


def test_enums_are_numbers_in_scripts():
    assert run("color == BLUE", {"color": 2}, {"RED": 1, "BLUE": 2})[0] == 1.0
    assert run("c := RED; c", enums={"RED": 1})[0] == 1.0
    assert run("'BLUE' == 2", enums={"BLUE": 2})[0] == 1.0


@pytest.mark.parametrize(
    "text, board, message",
    [
        ("x = 1", {}, r"entry \[x\] doesn't exist, yet; use the operator \[:=\]"),
        ("y + 1", {}, "variable not found: y"),
        ("'a' - 1", {}, "operation '-' not permitted"),
        ("s = 3", {"s": "text"}, "error assigning 3 to entry \\[s\\]"),
        ("n += 'x'", {"n": 1}, "error assigning '1x' to entry \\[n\\]"),
        ("1.5 & 1", {}, "not an integer"),
        ("1 == 'abc'", {}, "cannot convert 'abc' to a number"),
    ],
)
def test_evaluation_errors_name_the_script(text, board, message):
    with pytest.raises(ScriptError) as info:
        run(text, board)
    assert f"error in script [{text}]" in str(info.value)
    assert re.search(message, str(info.value))


@pytest.mark.parametrize(
    "text, message",
    [
        ("a := ", "parse error at position 5: expected an operand"),
        ("(1 + 2", "expected '\\)'"),
        ("1 ? 2", "expected ':' in ternary expression"),
        ("3foo", "invalid token '3foo'"),
        ("'open", "invalid token"),
        ("", "empty script"),
        ("1 + 2 := 3", None),
    ],
)
def test_parse_errors_say_where(text, message):
    if message is None:
        with pytest.raises(ScriptError, match="not a blackboard entry"):
            Script(text)
        return
    with pytest.raises(ScriptError, match=message):
        Script(text)


def test_root_entries_with_at():
    parent = Blackboard({"level": 1})
    child = Blackboard(parent=parent)
    Script("@level += 1; local := @level").run(ScriptEnv(child))
    assert parent["level"] == 2 and child.entries() == {"local": 2}
