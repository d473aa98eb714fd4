"""A mission's robot seen through the log: handles named in the log, results folded from the robot's reports."""

from __future__ import annotations

import pytest

from orchestrator.events import ActionAccepted, ActionEnded
from orchestrator.robot import ActionRejected, ActionStatus
from orchestrator.runtime.bus import LoggedRobot, action_id, action_number, command_args


def robot() -> LoggedRobot:
    return LoggedRobot("m1", "idmind", lambda: 4.0, lambda: {"dock", "warehouse_1"})


def test_actions_are_numbered_in_start_order_and_named_for_the_log():
    bus = robot()
    a = bus.start("undock", {"r": "idmind"})
    b = bus.start("move_base", {"source": "dock", "destination": "warehouse_1", "r": "idmind"})
    assert (a.id, b.id) == (1, 2)
    assert (bus.action_id(a), bus.action_id(b)) == ("m1/a1", "m1/a2")
    assert action_number("m1", "m1/a2") == 2 and action_number("m2", "m1/a2") is None
    assert command_args("move_base", ("dock", "warehouse_1", "idmind"))["destination"] == "warehouse_1"


def test_a_poll_reads_running_until_the_robot_reports_the_end():
    bus = robot()
    h = bus.start("undock", {"r": "idmind"})
    assert bus.poll(h).status is ActionStatus.RUNNING
    assert not bus.observe(ActionAccepted("idmind", "m1", "m1/a1"), 0.0)
    assert bus.poll(h).status is ActionStatus.RUNNING
    assert bus.observe(ActionEnded("idmind", "m1", "m1/a1", "FAILURE", "SoftwareError", "stuck", {"x": 1}), 2.0)
    result = bus.poll(h)
    assert (result.status, result.failure_kind, result.detail, dict(result.data)) == (
        ActionStatus.FAILURE, "SoftwareError", "stuck", {"x": 1},
    )  # fmt: skip


def test_reports_of_other_missions_and_of_halted_actions_change_nothing():
    bus = robot()
    h = bus.start("undock", {"r": "idmind"})
    assert not bus.observe(ActionEnded("idmind", "m2", "m2/a1", "SUCCESS"))
    bus.halt(h)
    assert bus.poll(h).status is ActionStatus.HALTED
    assert not bus.observe(ActionEnded("idmind", "m1", "m1/a1", "SUCCESS"))  # the node recorded its own end
    assert bus.poll(h).status is ActionStatus.HALTED and bus.running == []


@pytest.mark.parametrize(
    "action, args, message",
    [
        ("fly", {"r": "idmind"}, "unknown action"),
        ("undock", {"r": "other"}, "drives idmind"),
        ("move_base", {"source": "dock", "destination": "moon", "r": "idmind"}, "unknown location 'moon'"),
    ],
)
def test_a_malformed_call_is_refused_at_once(action, args, message):
    with pytest.raises(ActionRejected, match=message):
        robot().start(action, args)


def test_the_clock_is_the_runtimes_and_the_robots_state_is_the_world_models():
    bus = robot()
    assert bus.now() == 4.0 and bus.robots() == ("idmind",)
    with pytest.raises(ActionRejected, match="world model"):
        bus.robot_state("idmind")
    assert action_id("m1", 7) == "m1/a7"
