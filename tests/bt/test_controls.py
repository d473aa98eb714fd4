import pytest

from orchestrator.bt import (
    FAILURE,
    RUNNING,
    SUCCESS,
    Fallback,
    Parallel,
    ReactiveFallback,
    ReactiveSequence,
    RecoveryNode,
    Sequence,
    SequenceWithMemory,
    TreeDefinitionError,
)
from tests.bt.conftest import act, cond, statuses


def test_sequence_succeeds_when_all_children_succeed_and_resets_them(make_tree):
    a, b = act("a"), act("b")
    tree = make_tree(Sequence(a, b))
    tree.tick()
    assert tree.status is SUCCESS
    assert statuses(a, b) == ["IDLE", "IDLE"]
    assert (a.starts, b.starts) == (1, 1)


def test_sequence_resumes_at_running_child_without_reticking_earlier(make_tree):
    a, b, c = act("a"), act("b", "RRS"), act("c")
    tree = make_tree(Sequence(a, b, c))
    tree.tick()
    assert tree.status is RUNNING and statuses(a, b, c) == ["SUCCESS", "RUNNING", "IDLE"]
    tree.tick()
    assert a.ticks == 1 and b.ticks == 2
    tree.tick()
    assert tree.status is SUCCESS and (a.ticks, b.ticks, c.ticks) == (1, 3, 1)


def test_sequence_fails_at_first_failure_without_ticking_later_children(make_tree):
    a, b, c = act("a"), act("b", "F"), act("c")
    tree = make_tree(Sequence(a, b, c))
    tree.tick()
    assert tree.status is FAILURE and c.ticks == 0
    assert statuses(a, b, c) == ["IDLE", "IDLE", "IDLE"]
    tree.tick()
    assert a.ticks == 2  # restarts from the first child after a failure


def test_sequence_with_memory_does_not_retick_succeeded_children_after_failure(make_tree):
    a, b, c = act("a"), act("b", "FS"), act("c")
    tree = make_tree(SequenceWithMemory(a, b, c))
    tree.tick()
    assert tree.status is FAILURE
    assert statuses(a, b, c) == ["SUCCESS", "IDLE", "IDLE"]
    tree.tick()
    assert tree.status is SUCCESS
    assert (a.ticks, b.ticks, c.ticks) == (1, 2, 1)


def test_sequence_with_memory_halt_resets_children_and_halts_running_one(make_tree):
    a, b = act("a"), act("b", "R")
    tree = make_tree(SequenceWithMemory(a, b))
    tree.tick()
    tree.halt()
    assert statuses(a, b) == ["IDLE", "IDLE"] and b.halts == 1
    tree.tick()  # BTCPP v4 keeps the position across halt: a is not re-run
    assert a.ticks == 1 and b.starts == 2


def test_reactive_sequence_reticks_from_first_child_each_tick(make_tree):
    c, a = cond("c", "SSS"), act("a", "RRS")
    tree = make_tree(ReactiveSequence(c, a))
    tree.tick()
    tree.tick()
    assert c.ticks == 2 and a.starts == 1 and tree.status is RUNNING
    tree.tick()
    assert tree.status is SUCCESS and c.ticks == 3


def test_reactive_sequence_halts_running_child_when_earlier_condition_fails(make_tree):
    c, a = cond("c", "SF"), act("a", "R")
    tree = make_tree(ReactiveSequence(c, a))
    tree.tick()
    assert a.status is RUNNING
    transitions = tree.tick()
    assert tree.status is FAILURE and a.halts == 1 and a.status.name == "IDLE"
    assert ("T/ReactiveSequence/a", "RUNNING", "IDLE") in transitions


def test_reactive_sequence_halts_later_children_when_earlier_one_runs(make_tree):
    first, second = act("first", "SR"), act("second", "R")
    tree = make_tree(ReactiveSequence(first, second))
    tree.tick()
    assert statuses(first, second) == ["SUCCESS", "RUNNING"]
    tree.tick()  # first now RUNNING: second must be halted
    assert statuses(first, second) == ["RUNNING", "IDLE"] and second.halts == 1


def test_fallback_returns_first_success_and_skips_later_children(make_tree):
    a, b, c = act("a", "F"), act("b", "S"), act("c")
    tree = make_tree(Fallback(a, b, c))
    tree.tick()
    assert tree.status is SUCCESS and c.ticks == 0
    assert statuses(a, b, c) == ["IDLE", "IDLE", "IDLE"]


def test_fallback_fails_when_all_fail_and_resumes_running_child(make_tree):
    a, b = act("a", "F"), act("b", "RF")
    tree = make_tree(Fallback(a, b))
    tree.tick()
    assert tree.status is RUNNING
    tree.tick()
    assert tree.status is FAILURE and a.ticks == 1 and b.ticks == 2


def test_reactive_fallback_reticks_conditions_and_halts_running_child_on_success(make_tree):
    c, a = cond("c", "FFS"), act("a", "R")
    tree = make_tree(ReactiveFallback(c, a))
    tree.tick()
    tree.tick()
    assert tree.status is RUNNING and a.starts == 1
    tree.tick()
    assert tree.status is SUCCESS and a.halts == 1 and a.status.name == "IDLE"


def test_reactive_fallback_fails_when_all_children_fail(make_tree):
    tree = make_tree(ReactiveFallback(cond("c", "F"), act("a", "F")))
    tree.tick()
    assert tree.status is FAILURE


def test_parallel_default_needs_all_successes_and_does_not_retick_completed(make_tree):
    a, b = act("a", "S"), act("b", "RRS")
    tree = make_tree(Parallel(a, b))
    tree.tick()
    assert tree.status is RUNNING and a.status is SUCCESS
    tree.tick()
    assert a.ticks == 1
    tree.tick()
    assert tree.status is SUCCESS and statuses(a, b) == ["IDLE", "IDLE"]


def test_parallel_fails_at_failure_count_and_halts_running_children(make_tree):
    a, b, c = act("a", "R"), act("b", "F"), act("c", "R")
    tree = make_tree(Parallel(a, b, c, success_count=1, failure_count=1))
    tree.tick()
    assert tree.status is FAILURE
    assert a.halts == 1 and c.ticks == 0 and statuses(a, b, c) == ["IDLE"] * 3


def test_parallel_success_threshold_halts_the_others(make_tree):
    a, b, c = act("a", "S"), act("b", "R"), act("c", "S")
    tree = make_tree(Parallel(a, b, c, success_count=2, failure_count=-1))
    tree.tick()
    assert tree.status is SUCCESS and b.halts == 1


def test_parallel_fails_when_success_becomes_impossible(make_tree):
    a, b, c = act("a", "F"), act("b", "F"), act("c", "R")
    tree = make_tree(Parallel(a, b, c, success_count=2, failure_count=3))
    tree.tick()
    assert tree.status is FAILURE and c.ticks == 0  # decided after b, as BTCPP checks per child


def test_parallel_negative_failure_count_counts_from_children(make_tree):
    a, b, c = act("a", "F"), act("b", "F"), act("c", "RS")
    tree = make_tree(Parallel(a, b, c, success_count=1, failure_count=-1))
    tree.tick()
    assert tree.status is RUNNING
    tree.tick()
    assert tree.status is SUCCESS


def test_parallel_rejects_thresholds_larger_than_children():
    with pytest.raises(TreeDefinitionError, match="success_count=3"):
        Parallel(act("a"), act("b"), success_count=3)


def test_recovery_node_succeeds_without_recovery_when_primary_succeeds(make_tree):
    p, r = act("p", "S"), act("r")
    tree = make_tree(RecoveryNode(p, r, number_of_retries=2))
    tree.tick()
    assert tree.status is SUCCESS and r.ticks == 0


def test_recovery_node_retries_primary_after_successful_recovery(make_tree):
    p, r = act("p", "FS"), act("r", "S")
    tree = make_tree(RecoveryNode(p, r, number_of_retries=1))
    tree.tick()
    assert tree.status is SUCCESS and p.ticks == 2 and r.ticks == 1


def test_recovery_node_retries_then_fails(make_tree):
    p, r = act("p", "F"), act("r", "S")
    tree = make_tree(RecoveryNode(p, r, number_of_retries=3))
    tree.tick()
    assert tree.status is FAILURE and p.ticks == 4 and r.ticks == 3


def test_recovery_node_fails_when_recovery_fails(make_tree):
    p, r = act("p", "F"), act("r", "F")
    tree = make_tree(RecoveryNode(p, r, number_of_retries=5))
    tree.tick()
    assert tree.status is FAILURE and p.ticks == 1 and r.ticks == 1


def test_recovery_node_waits_for_running_recovery_then_retries(make_tree):
    p, r = act("p", "FR"), act("r", "RS")
    tree = make_tree(RecoveryNode(p, r))
    tree.tick()
    assert tree.status is RUNNING and statuses(p, r) == ["IDLE", "RUNNING"]
    tree.tick()
    assert tree.status is RUNNING and statuses(p, r) == ["RUNNING", "IDLE"]


def test_recovery_node_halt_resets_retry_count(make_tree):
    p2, r2 = act("p2", "FRF"), act("r2", "SR")
    node2 = RecoveryNode(p2, r2, number_of_retries=1)
    tree2 = make_tree(node2)
    tree2.tick()  # p2 F, r2 S, retry: p2 R
    assert tree2.status is RUNNING and node2._retries == 1
    tree2.halt()
    assert p2.halts == 1
    tree2.tick()  # p2 F: a fresh retry budget lets the recovery run again
    assert r2.ticks == 2 and tree2.status is RUNNING


def test_recovery_node_zero_retries_fails_on_first_failure(make_tree):
    p, r = act("p", "F"), act("r")
    tree = make_tree(RecoveryNode(p, r, number_of_retries=0))
    tree.tick()
    assert tree.status is FAILURE and r.ticks == 0


def test_controls_reject_missing_children():
    with pytest.raises(TreeDefinitionError, match="at least 1"):
        Sequence()
