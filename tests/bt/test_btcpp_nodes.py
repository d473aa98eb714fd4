"""BT.CPP 4.10 built-in nodes and pre/post-condition attributes, on small trees with scripted leaves."""

from __future__ import annotations

import pytest

from orchestrator.bt import FAILURE, RUNNING, SKIPPED, SUCCESS, Blackboard, Registry, TreeExecutionError, load_tree
from orchestrator.bt.testing import ManualClock, ScriptedAction


def _tree(body: str, board: dict | None = None, **leaves: str):
    reg = Registry()
    for name, script in leaves.items():

        def __init__(self, name=None, *, ports=None, id=None, _script=script):
            ScriptedAction.__init__(self, name, _script)
            self.id = id or self.id
            self.name = name or self.id

        reg.register(type(name, (ScriptedAction,), {"__slots__": (), "__init__": __init__}), name)
    clock = ManualClock()
    xml = f'<root BTCPP_format="4"><BehaviorTree ID="T">{body}</BehaviorTree></root>'
    return load_tree(xml, reg, clock=clock, blackboard=Blackboard(board or {})), clock


def test_skip_if_leaves_the_node_idle_and_a_sequence_of_skipped_children_is_skipped():
    tree, _ = _tree('<Sequence><a _skipIf="go == 0"/><b _skipIf="true"/></Sequence>', {"go": 0}, a="S", b="S")
    assert tree.tick() == [] and tree.last_status is SKIPPED and tree.status.name == "IDLE"
    tree.blackboard["go"] = 1
    tree.tick()
    assert tree.last_status is SUCCESS and tree.node("T/Sequence/a").ticks == 1 and tree.node("T/Sequence/b").ticks == 0


def test_success_and_failure_if_replace_the_tick_and_run_post_conditions():
    tree, _ = _tree(
        '<Fallback><a _failureIf="n &gt; 0" _onFailure="log := \'a failed\'"/><b _successIf="true" _post="n += 1"/></Fallback>',
        {"n": 1},
        a="S",
        b="F",
    )
    tree.tick()
    assert tree.status is SUCCESS and tree.blackboard["log"] == "a failed" and tree.blackboard["n"] == 2
    assert tree.node("T/Fallback/a").ticks == tree.node("T/Fallback/b").ticks == 0


def test_while_halts_a_running_node_when_it_turns_false_and_on_halted_runs():
    tree, _ = _tree('<Sequence><a _while="busy" _onHalted="stopped := 1"/></Sequence>', {"busy": True}, a="R")
    tree.tick()
    assert tree.status is RUNNING
    tree.blackboard["busy"] = False
    tree.tick()
    a = tree.node("T/Sequence/a")
    assert a.halts == 1 and tree.blackboard["stopped"] == 1 and tree.last_status is SKIPPED


def test_sleep_and_delay_follow_the_injected_clock_only():
    tree, clock = _tree('<Sequence><Sleep msec="300"/><Delay delay_msec="200"><a/></Delay></Sequence>', a="S")
    statuses = []
    for _ in range(8):
        tree.tick()
        statuses.append(tree.status.name[0])
        clock.advance(0.1)
    assert "".join(statuses) == "RRRRRSRR"  # 300 ms sleep, then 200 ms delay, then a (at 0.5 s), then again
    assert tree.node("T/Sequence/Delay/a").ticks == 1


def test_timeout_reads_msec_from_the_blackboard():
    tree, clock = _tree('<Timeout msec="{limit}"><a/></Timeout>', {"limit": 250}, a="R")
    for _ in range(3):
        tree.tick()
        clock.advance(0.1)
    tree.tick()
    assert tree.status is FAILURE and tree.node("T/Timeout/a").halts == 1


def test_switch_picks_the_case_by_value_or_enum_and_defaults_to_the_last_child():
    reg_tree, _ = _tree(
        '<Switch3 variable="{mode}" case_1="1" case_2="dock" case_3="3"><a/><b/><c/><d/></Switch3>',
        {"mode": "dock"},
        a="S",
        b="F",
        c="S",
        d="S",
    )
    reg_tree.tick()
    assert reg_tree.status is FAILURE and reg_tree.node("T/Switch3/b").ticks == 1
    reg_tree.blackboard["mode"] = 1.0
    reg_tree.tick()
    assert reg_tree.status is SUCCESS and reg_tree.node("T/Switch3/a").ticks == 1
    reg_tree.blackboard["mode"] = "nothing"
    reg_tree.tick()
    assert reg_tree.node("T/Switch3/d").ticks == 1


def test_loop_pops_values_into_its_output_port():
    tree, _ = _tree(
        '<Sequence><Script code="sum := 0"/><LoopInt queue="3;4;5" value="{v}"><Script code="sum += v"/></LoopInt></Sequence>'
    )
    for _ in range(4):
        tree.tick()
    assert tree.blackboard["sum"] == 12 and tree.status is SUCCESS


def test_run_once_then_skip_and_try_catch():
    tree, _ = _tree("<Sequence><RunOnce><a/></RunOnce><TryCatch><b/><c/></TryCatch></Sequence>", a="S", b="F", c="S")
    tree.tick()
    assert tree.status is FAILURE and tree.node("T/Sequence/TryCatch/c").ticks == 1
    tree.tick()
    assert tree.node("T/Sequence/RunOnce/a").ticks == 1  # skipped the second time


def test_missing_blackboard_count_is_an_error_naming_the_node():
    tree, _ = _tree('<Repeat num_cycles="{n}"><a/></Repeat>', a="S")
    with pytest.raises(TreeExecutionError, match="T/Repeat: input port 'num_cycles': blackboard has no entry 'n'"):
        tree.tick()


def test_set_and_unset_blackboard_and_entry_updates():
    tree, _ = _tree(
        '<ReactiveSequence><WasEntryUpdated entry="x"/><SetBlackboard value="7" output_key="x"/>'
        '<a/><UnsetBlackboard key="x"/></ReactiveSequence>',
        {"x": 1},
        a="RS",
    )
    tree.tick()  # x was set before the node first looked: updated
    assert tree.status is RUNNING and tree.blackboard["x"] == 7  # the entry held an int: the text is parsed
    tree.tick()  # written again by SetBlackboard since: updated, then a succeeds and x goes
    assert tree.status is SUCCESS and "x" not in tree.blackboard
    tree.tick()
    assert tree.status is FAILURE  # x gone: not updated
