import pytest

from orchestrator.bt import (
    FAILURE,
    RUNNING,
    SUCCESS,
    ForceFailure,
    ForceSuccess,
    Inverter,
    KeepRunningUntilFailure,
    Repeat,
    RetryUntilSuccessful,
    Sequence,
    Timeout,
    TreeDefinitionError,
    TreeExecutionError,
)
from orchestrator.bt.testing import ManualClock
from tests.bt.conftest import act


@pytest.mark.parametrize("script, expected", [("S", FAILURE), ("F", SUCCESS), ("R", RUNNING)])
def test_inverter_swaps_success_and_failure(make_tree, script, expected):
    tree = make_tree(Inverter(act("a", script)))
    tree.tick()
    assert tree.status is expected


@pytest.mark.parametrize(
    "node, script, expected",
    [
        (ForceSuccess, "F", SUCCESS),
        (ForceSuccess, "S", SUCCESS),
        (ForceSuccess, "R", RUNNING),
        (ForceFailure, "S", FAILURE),
        (ForceFailure, "F", FAILURE),
        (ForceFailure, "R", RUNNING),
    ],
)
def test_force_decorators_override_completed_status_only(make_tree, node, script, expected):
    a = act("a", script)
    tree = make_tree(node(a))
    tree.tick()
    assert tree.status is expected
    assert a.status is (RUNNING if script == "R" else a.status.IDLE)


def test_keep_running_until_failure_restarts_a_succeeding_child(make_tree):
    a = act("a", "SSRF")
    tree = make_tree(KeepRunningUntilFailure(a))
    for expected in (RUNNING, RUNNING, RUNNING, FAILURE):
        tree.tick()
        assert tree.status is expected
    assert a.starts == 3


def test_retry_until_successful_retries_within_one_tick(make_tree):
    a = act("a", "FFS")
    tree = make_tree(RetryUntilSuccessful(a, num_attempts=3))
    tree.tick()
    assert tree.status is SUCCESS and a.starts == 3


def test_retry_until_successful_fails_after_num_attempts(make_tree):
    a = act("a", "F")
    tree = make_tree(RetryUntilSuccessful(a, num_attempts=3))
    tree.tick()
    assert tree.status is FAILURE and a.starts == 3
    tree.tick()
    assert a.starts == 6  # the attempt count was reset on completion


def test_retry_until_successful_counts_attempts_across_running_ticks(make_tree):
    a = act("a", "RFRFRF")
    tree = make_tree(RetryUntilSuccessful(a, num_attempts=2))
    statuses = []
    for _ in range(4):
        tree.tick()
        statuses.append(tree.status)
    assert statuses == [RUNNING, RUNNING, FAILURE, RUNNING]


def test_retry_until_successful_halt_resets_attempts(make_tree):
    a = act("a", "FRFRFR")
    node = RetryUntilSuccessful(a, num_attempts=2)
    tree = make_tree(node)
    tree.tick()  # attempt 1 F, attempt 2 R
    tree.halt()
    assert a.halts == 1
    tree.tick()  # fresh budget: F then R again, still running
    assert tree.status is RUNNING


def test_repeat_succeeds_after_num_cycles_and_fails_on_first_failure(make_tree):
    a = act("a", "S")
    tree = make_tree(Repeat(a, num_cycles=4))
    tree.tick()
    assert tree.status is SUCCESS and a.starts == 4
    b = act("b", "SF")
    tree2 = make_tree(Repeat(b, num_cycles=4))
    tree2.tick()
    assert tree2.status is FAILURE and b.starts == 2


def test_repeat_keeps_count_across_running_child(make_tree):
    a = act("a", "RSRS")
    tree = make_tree(Repeat(a, num_cycles=2))
    seen = []
    for _ in range(3):
        tree.tick()
        seen.append(tree.status)
    assert seen == [RUNNING, RUNNING, SUCCESS]


def test_timeout_fails_and_halts_child_at_deadline_on_sim_clock(make_tree):
    clock = ManualClock(10.0)
    a = act("a", "R")
    tree = make_tree(Timeout(a, msec=500), clock=clock)
    tree.tick()
    clock.advance(0.4)
    tree.tick()
    assert tree.status is RUNNING and a.ticks == 2
    clock.advance(0.1)
    transitions = tree.tick()
    assert tree.status is FAILURE and a.halts == 1 and a.ticks == 2
    assert transitions == [("T/Timeout/a", "RUNNING", "IDLE"), ("T/Timeout", "RUNNING", "FAILURE")]


def test_timeout_passes_child_result_before_deadline_and_restarts_clock(make_tree):
    clock = ManualClock()
    a = act("a", "RSR")
    tree = make_tree(Timeout(a, msec=1000), clock=clock)
    tree.tick()
    clock.advance(0.9)
    tree.tick()
    assert tree.status is SUCCESS
    clock.advance(0.9)
    tree.tick()  # new start: 0.0 s elapsed
    assert tree.status is RUNNING


def test_timeout_without_clock_is_an_error_naming_the_node(make_tree):
    tree = make_tree(Sequence(Timeout(act("a"), msec=5)))
    with pytest.raises(TreeExecutionError, match="T/Sequence/Timeout: Timeout needs a clock"):
        tree.tick()


@pytest.mark.parametrize(
    "build", [lambda: Repeat(act("a"), -2), lambda: RetryUntilSuccessful(act("a"), -5), lambda: Timeout(act("a"), -1)]
)
def test_decorators_reject_invalid_counts(build):
    with pytest.raises(TreeDefinitionError):
        build()
