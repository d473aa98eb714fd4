"""Mission and robot commands on a real log: written once, refused once the mission ended, reboot requests answered."""

from __future__ import annotations

import pytest

from orchestrator.events import (
    CancellationRequested,
    GoalAccepted,
    HelpRequested,
    MissionAborted,
    OrderAdded,
    PolicyConfigured,
    RobotServiceChanged,
    RobotStatusChanged,
)
from orchestrator.service.mission_commands import (
    CommandReused,
    MissionNotFound,
    MissionStateConflict,
    change_service,
    mission_command,
    open_reboot_requests,
)
from orchestrator.service.views import MissionBoard
from orchestrator.store import ANY_VERSION, NO_STREAM, open_store

ORDER = {"order_id": "o2", "component_type": "box", "destination": "workstation_2"}


@pytest.fixture
def store(any_url):
    with open_store(any_url) as s:
        yield s


def _mission(store, mission_id: str, robot: str = "idmind") -> None:
    store.append(f"mission-{mission_id}", [PolicyConfigured(), GoalAccepted(mission_id, robot, ())], NO_STREAM)


def test_a_command_is_written_once_per_key_and_a_key_names_one_command(store):
    _mission(store, "m1")
    first = mission_command(store, "m1", OrderAdded("m1", ORDER), "order", "k1")
    again = mission_command(store, "m1", OrderAdded("m1", ORDER), "order", "k1")
    assert first.created and not again.created and first.position == again.position
    with pytest.raises(CommandReused):
        mission_command(store, "m1", CancellationRequested("m1"), "order", "k1")
    with pytest.raises(MissionNotFound):
        mission_command(store, "nope", OrderAdded("nope", ORDER), "order")


def test_a_command_to_an_ended_mission_is_refused(store):
    _mission(store, "m1")
    store.append("mission-m1", [MissionAborted("m1", "test")], ANY_VERSION)
    with pytest.raises(MissionStateConflict, match="has ended"):
        mission_command(store, "m1", OrderAdded("m1", ORDER), "order")


def test_returning_a_robot_to_service_answers_its_reboot_requests(store):
    _mission(store, "m1")
    _mission(store, "m2", robot="other")
    store.append(
        "mission-m1",
        [HelpRequested("m1", "m1-h1", "mission aborted: exhausted", ("reboot",)), MissionAborted("m1", "exhausted")],
        ANY_VERSION,
    )
    store.append("mission-m2", [HelpRequested("m2", "m2-h1", "mission aborted", ("reboot",))], ANY_VERSION)
    store.append("world", [RobotStatusChanged("idmind", "NonCandidateForMission", "exhausted")], ANY_VERSION)
    board = MissionBoard()
    board.apply(store.read_all(decode=False))
    assert {r["request_id"] for r in board.help_requests("all") if not r["answered"]} == {"m1-h1", "m2-h1"}
    # m1 ended, but its reboot request waits for a person: it stays in the inbox, and is not "answered"
    assert {r["request_id"] for r in board.help_requests("pending")} == {"m1-h1", "m2-h1"}
    assert board.help_requests("answered") == []
    answers = open_reboot_requests(store.read_all(decode=False), "idmind", board.answered)
    assert answers == ("m1-h1",)
    recorded = change_service(store, RobotServiceChanged("idmind", True, "ana", "rebooted", answers), "r1")
    again = change_service(store, RobotServiceChanged("idmind", True, "ana", "rebooted", answers), "r1")
    assert recorded.created and not again.created and recorded.position == again.position
    board.apply(store.read_all(recorded.position, decode=False))
    assert "m1-h1" in board.answered and "m2-h1" not in board.answered
    assert [r["request_id"] for r in board.help_requests("pending")] == ["m2-h1"]
    assert [r["request_id"] for r in board.help_requests("answered")] == ["m1-h1"]
    assert board.robot_status["idmind"] == "CandidateForMission"
    assert open_reboot_requests(store.read_all(decode=False), "idmind", board.answered) == ()


def test_a_written_plan_is_checked_in_a_world_where_the_robot_carries_what_it_loaded(store):
    """The simulator records a load as the box's location being the robot (no `carrying` report):
    the written plan's world must still put box_1 on idmind, not nowhere."""
    from orchestrator.events import InventoryChanged
    from orchestrator.knowledge.bootstrap import ensure_world_loaded
    from orchestrator.service.mission_commands import written_plan_world
    from orchestrator.service.views import fold_mission

    ensure_world_loaded(store)
    order = {"order_id": "o1", "component_type": "box", "component": "box_1", "destination": "workstation_1"}
    store.append("mission-m", [PolicyConfigured(), GoalAccepted("m", "idmind", (order,))], NO_STREAM)
    store.append("world", [InventoryChanged("box_1", "box", "idmind", "warehouse_1")], ANY_VERSION)
    view = fold_mission("m", store.read_stream("mission-m"))
    world = written_plan_world(store, view)
    (robot,) = world.robots
    assert robot.carrying == "box_1"
    assert [c.location for c in world.components if c.name == "box_1"] == [None]
