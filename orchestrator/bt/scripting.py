"""BehaviorTree.CPP's scripting language: parse once, evaluate against a blackboard.

The grammar is BT.CPP 4.10's (`script_tokenizer.cpp`, `script_parser.cpp`): a
Pratt parser with its binding powers — assignments `:= = += -= *= /=`, ternary
`?:`, `|| &&`, chained comparisons, `| ^ &`, `+ - ..`, `* /`, prefix `- ~ !` —
and statements separated by optional `;`. Values follow BT.CPP's `Any`: numbers
(results of arithmetic are floats), strings, enums looked up by name. It
parses and evaluates; it knows nothing of nodes or XML.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping
from typing import Any

from orchestrator.bt.core import TreeError

#: Equality tolerance of BT.CPP's comparisons of doubles (float epsilon).
_EPS = 1.1920928955078125e-07

Value = Any
Evaluator = Callable[["ScriptEnv"], Value]


class ScriptError(TreeError):
    """A script does not parse, or failed while evaluated."""


class ScriptEnv:
    """What a script sees: the node's blackboard, the registry's enums, a write counter."""

    __slots__ = ("blackboard", "enums", "writes")

    def __init__(self, blackboard: Any, enums: Mapping[str, int] | None = None) -> None:
        self.blackboard = blackboard
        self.enums = enums or {}
        self.writes = 0


# -- tokens ---------------------------------------------------------------------
_TOKEN = re.compile(
    r"""(?P<ws>[ \t\r\n]+)
      | (?P<str>'[^']*')
      | (?P<hex>0[xX][0-9a-fA-F]+(?![\w.]))
      | (?P<real>(?:\d+\.\d+(?:[eE][+-]?\d+)?|\d+[eE][+-]?\d+)(?![A-Za-z_@]))
      | (?P<int>\d+(?!\.\d)(?![A-Za-z_@]))(?:(?=\.\.)|(?!\.))
      | (?P<name>[A-Za-z_@][A-Za-z0-9_]*)
      | (?P<op>\.\.|&&|\|\||==|!=|<=|>=|:=|\+=|-=|\*=|/=|[-+*/&|^~!<>=?:();])
    """,
    re.VERBOSE,
)

_ASSIGN = {":=", "=", "+=", "-=", "*=", "/="}
_COMPARE = {"==", "!=", "<", ">", "<=", ">="}
_LBP = {
    **dict.fromkeys(_ASSIGN, 2),
    "?": 4,
    "||": 6,
    "&&": 8,
    **dict.fromkeys(_COMPARE, 10),
    "|": 12,
    "^": 12,
    "&": 14,
    "+": 16,
    "-": 16,
    "..": 16,
    "*": 18,
    "/": 18,
}
_PREFIX_BP = 20


def _tokenize(text: str) -> list[tuple[str, Any, int]]:
    out: list[tuple[str, Any, int]] = []
    pos = 0
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if m is None:
            raise ScriptError(f"invalid token {text[pos : pos + 10]!r} at position {pos}")
        kind = m.lastgroup or ""
        tok = m.group()
        if kind == "str":
            out.append(("lit", tok[1:-1], pos))
        elif kind == "hex":
            out.append(("lit", int(tok, 16), pos))
        elif kind == "real":
            out.append(("lit", float(tok), pos))
        elif kind == "int":
            out.append(("lit", int(tok), pos))
        elif kind == "name":
            if tok in ("true", "false"):
                out.append(("lit", 1.0 if tok == "true" else 0.0, pos))
            else:
                out.append(("name", tok, pos))
        elif kind == "op":
            out.append(("op", tok, pos))
        pos = m.end()
    out.append(("end", None, pos))
    return out


# -- values (BT.CPP's Any rules) ---------------------------------------------------------
def _is_number(v: Any) -> bool:
    return isinstance(v, int | float)


def _string_to_double(text: str, env: ScriptEnv) -> float:
    if text == "true":
        return 1.0
    if text == "false":
        return 0.0
    if text in env.enums:
        return float(env.enums[text])
    try:
        return float(text)
    except ValueError:
        raise ScriptError(f"cannot convert {text!r} to a number") from None


def to_bool(v: Any) -> bool:
    """A script result as a boolean, as BT.CPP's `Any::cast<bool>()`."""
    if isinstance(v, bool):
        return v
    if _is_number(v):
        return v != 0
    if isinstance(v, str):
        low = v.strip().lower()
        if low in ("true", "1"):
            return True
        if low in ("false", "0"):
            return False
        try:
            return float(low) != 0
        except ValueError:
            pass
    raise ScriptError(f"{v!r} is not a boolean")


def _as_int(v: Any) -> int:
    f = float(v)
    if not f.is_integer():
        raise ScriptError("Binary operators are not allowed if one of the operands is not an integer")
    return int(f)


def format_number(v: Any) -> str:
    """A number as BT.CPP's scripts turn it into a string (integral floats without decimals)."""
    if isinstance(v, bool):
        return "1" if v else "0"
    if isinstance(v, float) and v.is_integer() and abs(v) < 1e16:
        return str(int(v))
    return str(v)


def _div(a: float, b: float) -> float:
    if b == 0:
        if a == 0 or math.isnan(a):
            return math.nan
        return math.copysign(math.inf, a) * math.copysign(1.0, b)
    return a / b


def _arith(op: str, lv: Any, rv: Any) -> Value:
    if _is_number(lv) and _is_number(rv):
        if op == "+":
            return float(lv) + float(rv)
        if op == "-":
            return float(lv) - float(rv)
        if op == "*":
            return float(lv) * float(rv)
        if op == "/":
            return _div(float(lv), float(rv))
        if op == "&":
            return float(_as_int(lv) & _as_int(rv))
        if op == "|":
            return float(_as_int(lv) | _as_int(rv))
        if op == "^":
            return float(_as_int(lv) ^ _as_int(rv))
        if op == "&&":
            return float(bool(lv) and bool(rv))
        if op == "||":
            return float(bool(lv) or bool(rv))
    elif isinstance(lv, str) and isinstance(rv, str) and op == "+":
        return lv + rv
    elif (
        op == ".."
        and (isinstance(lv, str) or isinstance(rv, str))
        and isinstance(lv, str | int | float)
        and isinstance(rv, str | int | float)
    ):
        return (lv if isinstance(lv, str) else format_number(lv)) + (rv if isinstance(rv, str) else format_number(rv))
    raise ScriptError(f"operation {op!r} not permitted between {lv!r} and {rv!r}")


def _compare(op: str, lv: Any, rv: Any, env: ScriptEnv) -> bool:
    if _is_number(lv) and _is_number(rv):
        a, b = float(lv), float(rv)
    elif isinstance(lv, str) and isinstance(rv, str):
        a, b = lv, rv  # type: ignore[assignment]
    elif isinstance(lv, str) and _is_number(rv):
        a, b = _string_to_double(lv, env), float(rv)
    elif _is_number(lv) and isinstance(rv, str):
        a, b = float(lv), _string_to_double(rv, env)
    else:
        raise ScriptError(f"can't mix different types in comparison: {type(lv).__name__} {op} {type(rv).__name__}")
    if op in ("==", "!="):
        same = abs(a - b) <= _EPS if isinstance(a, float) else a == b
        return same if op == "==" else not same
    if op == "<":
        return a < b
    if op == ">":
        return a > b
    if op == "<=":
        return a <= b
    return a >= b


def _assign(op: str, key: str, value: Any, env: ScriptEnv) -> Value:
    bb = env.blackboard
    exists = key in bb
    if not exists and op != ":=":
        raise ScriptError(f"the blackboard entry [{key}] doesn't exist, yet; use the operator [:=] to create a new one")
    old = bb.get(key, None) if exists else None
    if op in (":=", "="):
        if old is None:
            new = value
        elif isinstance(value, str) and not isinstance(old, str):
            if not _is_number(old):
                raise ScriptError(f"entry [{key}]: the right operand is a string, can't convert it")
            new = _string_to_double(value, env)
            new = _convert_like(old, new, key)
        else:
            new = _convert_like(old, value, key)
    else:
        if old is None:
            raise ScriptError(f"the left operand of the operator [{op}] is not initialized")
        if _is_number(value):
            if not _is_number(old):
                raise ScriptError("this assignment operator can't be used with a non-numeric type")
            new = _arith(op[0], old, value)
            new = _convert_like(old, new, key)
        elif isinstance(value, str):
            if op != "+=":
                raise ScriptError("operator not supported for strings")
            new = _convert_like(old, (old if isinstance(old, str) else format_number(old)) + value, key)
        else:
            raise ScriptError(f"cannot apply [{op}] to {value!r}")
    bb.set(key, new)
    env.writes += 1
    return new


def _convert_like(old: Any, value: Any, key: str) -> Any:
    """`value` in the type of the entry's current value, as BT.CPP's `Any::copyInto` (no lossy casts)."""
    if isinstance(old, bool) and _is_number(value):
        if value in (0, 1):
            return bool(value)
    elif isinstance(old, int) and not isinstance(old, bool) and _is_number(value):
        if float(value).is_integer():
            return int(value)
    elif isinstance(old, float) and _is_number(value):
        return float(value)
    elif (
        (isinstance(old, str) and isinstance(value, str))
        or type(old) is type(value)
        or not isinstance(old, bool | int | float | str)
    ):
        return value
    raise ScriptError(f"error assigning {value!r} to entry [{key}] holding {type(old).__name__} {old!r}")


# -- parser -----------------------------------------------------------------------
class _Parser:
    def __init__(self, text: str) -> None:
        self.text = text
        self.toks = _tokenize(text)
        self.i = 0

    def peek(self) -> tuple[str, Any, int]:
        return self.toks[self.i]

    def advance(self) -> tuple[str, Any, int]:
        tok = self.toks[self.i]
        if tok[0] != "end":
            self.i += 1
        return tok

    def fail(self, message: str) -> ScriptError:
        _, value, pos = self.peek()
        got = "end of script" if value is None else repr(str(value))
        return ScriptError(f"parse error at position {pos}: {message} (got {got})")

    def statements(self) -> list[tuple]:
        out = []
        while self.peek()[0] != "end":
            out.append(self.expr(0))
            while self.peek()[:2] == ("op", ";"):
                self.advance()
        return out

    def prefix(self) -> tuple:
        kind, value, _ = self.peek()
        if kind == "op" and value in ("-", "~", "!"):
            self.advance()
            return ("unary", value, self.expr(_PREFIX_BP))
        if kind == "op" and value == "(":
            self.advance()
            inner = self.expr(0)
            if self.peek()[:2] != ("op", ")"):
                raise self.fail("expected ')'")
            self.advance()
            return inner
        if kind == "lit":
            self.advance()
            return ("lit", value)
        if kind == "name":
            self.advance()
            return ("name", value)
        raise self.fail("expected an operand")

    def expr(self, min_bp: int) -> tuple:
        left = self.prefix()
        while True:
            kind, op, _ = self.peek()
            lbp = _LBP.get(op, -1) if kind == "op" else -1
            if lbp < 0 or lbp < min_bp:
                return left
            self.advance()
            if op in _ASSIGN:
                return ("assign", op, left, self.expr(0))
            if op == "?":
                then = self.expr(0)
                if self.peek()[:2] != ("op", ":"):
                    raise self.fail("expected ':' in ternary expression")
                self.advance()
                return ("if", left, then, self.expr(4))
            if op in _COMPARE:
                ops, operands = [op], [left, self.expr(11)]
                while self.peek()[0] == "op" and self.peek()[1] in _COMPARE:
                    ops.append(self.advance()[1])
                    operands.append(self.expr(11))
                left = ("cmp", tuple(ops), tuple(operands))
                continue
            left = ("bin", op, left, self.expr(lbp + 1))


# -- compiling the tree into closures -----------------------------------------------
def _compile(node: tuple) -> Evaluator:
    tag = node[0]
    if tag == "lit":
        value = node[1]
        return lambda env: value
    if tag == "name":
        name = node[1]

        def read(env: ScriptEnv) -> Value:
            if name in env.enums:
                return float(env.enums[name])
            try:
                return env.blackboard.get(name)
            except KeyError:
                raise ScriptError(f"variable not found: {name}") from None

        return read
    if tag == "unary":
        op, operand = node[1], _compile(node[2])

        def unary(env: ScriptEnv) -> Value:
            v = operand(env)
            if not _is_number(v):
                raise ScriptError(f"invalid operator {op!r} for {v!r}")
            if op == "-":
                return -float(v)
            if op == "~":
                return float(~_as_int(v))
            return float(not v)

        return unary
    if tag == "bin":
        op, lhs, rhs = node[1], _compile(node[2]), _compile(node[3])
        return lambda env: _arith(op, lhs(env), rhs(env))
    if tag == "cmp":
        ops, operands = node[1], [_compile(n) for n in node[2]]

        def compare(env: ScriptEnv) -> Value:
            lv = operands[0](env)
            for op, nxt in zip(ops, operands[1:]):
                rv = nxt(env)
                if not _compare(op, lv, rv, env):
                    return 0.0
                lv = rv
            return 1.0

        return compare
    if tag == "if":
        cond, then, other = _compile(node[1]), _compile(node[2]), _compile(node[3])

        def choose(env: ScriptEnv) -> Value:
            v = cond(env)
            ok = (len(v) > 0) if isinstance(v, str) else float(v) != 0.0
            return then(env) if ok else other(env)

        return choose
    if tag == "assign":
        op, target, rhs = node[1], node[2], _compile(node[3])
        if target[0] != "name":
            raise ScriptError("assignment left operand is not a blackboard entry")
        key = target[1]
        return lambda env: _assign(op, key, rhs(env), env)
    raise AssertionError(tag)


class Script:
    """A parsed script: `Script(text)` raises ScriptError if it does not parse; `run(env)` evaluates it."""

    __slots__ = ("_steps", "text")

    def __init__(self, text: str) -> None:
        self.text = text
        statements = _Parser(text).statements()
        if not statements:
            raise ScriptError("empty script")
        self._steps = tuple(_compile(s) for s in statements)

    def run(self, env: ScriptEnv) -> Value:
        """Evaluate every statement; the last one's value (ScriptError naming the script on failure)."""
        try:
            value = None
            for step in self._steps:
                value = step(env)
            return value
        except ScriptError as exc:
            raise ScriptError(f"error in script [{self.text}]: {exc}") from None

    def __repr__(self) -> str:
        return f"Script({self.text!r})"


def validate_script(text: str) -> str | None:
    """None if `text` parses, else the parse error."""
    try:
        Script(text)
    except ScriptError as exc:
        return str(exc)
    return None


__all__ = ["Script", "ScriptEnv", "ScriptError", "format_number", "to_bool", "validate_script"]
