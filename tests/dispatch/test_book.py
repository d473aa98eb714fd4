"""The dispatcher on a real log: goals without a robot assigned, queued work moved, the decisions replayed."""

from __future__ import annotations

import dataclasses

import pytest

from orchestrator.dispatch.assign import DispatchPolicy
from orchestrator.dispatch.book import FleetBook
from orchestrator.dispatch.desk import DispatchDesk
from orchestrator.dispatch.verify import verify_dispatch
from orchestrator.events import (
    GoalAccepted,
    ObservationRecorded,
    PolicyConfigured,
    RobotServiceChanged,
    TaskAssigned,
    TaskReassigned,
    TreeTicked,
)
from orchestrator.knowledge.bootstrap import ensure_world_loaded
from orchestrator.knowledge.scenario_world import world_for_scenario
from orchestrator.replay.memlog import MemoryLog
from orchestrator.service.goals import GoalIn, accept_goal
from orchestrator.store import ANY_VERSION

ORDER = {"order_id": "o1", "component_type": "box", "destination": "drop_s1"}


@pytest.fixture
def log() -> MemoryLog:
    store = MemoryLog()
    ensure_world_loaded(store, world=world_for_scenario("warehouse"))
    return store


def _goal(store, desk, mission_id: str, order: dict | None = None, robot: str | None = None):
    goal = GoalIn.model_validate({"mission_id": mission_id, "robot": robot, "orders": [order or ORDER]})
    return accept_goal(store, goal, PolicyConfigured(), dispatcher=desk)


def _events(store, kind):
    return [r.event for r in store.read_all() if isinstance(r.event, kind)]


def _out_of_service(store, robot: str) -> None:
    store.append("world", [RobotServiceChanged(robot, False, "op", "test")], ANY_VERSION)


def test_a_goal_without_a_robot_goes_to_the_nearest_robot_with_every_candidate_recorded(log):
    desk = DispatchDesk(log)
    accepted = _goal(log, desk, "m1", {**ORDER, "component": "box_pick_1_1e_01"})
    (assigned,) = _events(log, TaskAssigned)
    (goal,) = _events(log, GoalAccepted)
    assert goal.robot == "" and accepted.robot == assigned.robot != ""
    costs = {c["robot"]: c["cost"] for c in assigned.candidates}
    assert len(costs) == 20 and costs[assigned.robot] == min(costs.values())
    assert all(c["excluded"] == "" for c in assigned.candidates)
    assert assigned.policy == DispatchPolicy().payload()


def test_an_out_of_service_or_flat_robot_is_excluded_with_its_reason(log):
    desk = DispatchDesk(log)
    first = _goal(log, desk, "m1", {**ORDER, "component": "box_pick_1_1e_01"}).robot
    _out_of_service(log, first)
    second = _goal(log, desk, "m2", {**ORDER, "component": "box_pick_1_1e_01"}).robot
    log.append(
        f"robot-{second}",
        [ObservationRecorded("sim", "pose", {"robot": second, "x": 1.5, "y": 2.5, "theta": 0.0, "battery": 0.1})],
        ANY_VERSION,
    )
    third = _goal(log, desk, "m3", {**ORDER, "component": "box_pick_1_1e_01"}).robot
    assert len({first, second, third}) == 3
    reasons = {c["robot"]: c["excluded"] for c in _events(log, TaskAssigned)[-1].candidates}
    assert reasons[first] == "out of service"
    assert reasons[second] == "battery 0.100 below the threshold 0.250"


def test_queued_work_of_a_robot_taken_out_of_service_moves_and_replays(log):
    desk = DispatchDesk(log)
    for robot in [f"amr_{k:02d}" for k in range(2, 21)]:
        _out_of_service(log, robot)
    for k in range(5):
        assert _goal(log, desk, f"m{k}").robot == "amr_01"
    log.append("world", [RobotServiceChanged("amr_02", True), RobotServiceChanged("amr_03", True)], ANY_VERSION)
    # m0 has begun on amr_01: it stays; the other four move.
    log.append("mission-m0", [TreeTicked("m0", 1, 0, (), inputs_through=log.last_position())], ANY_VERSION)
    _out_of_service(log, "amr_01")
    desk.catch_up()
    moves = desk.reassign()
    assert sorted(m.mission_id for m in moves) == ["m1", "m2", "m3", "m4"]
    assert {m.robot for m in moves} <= {"amr_02", "amr_03"}
    assert all(m.previous_robot == "amr_01" and m.reason.startswith("out of service") for m in moves)
    for m in moves:
        log.append(f"mission-{m.mission_id}", [m], ANY_VERSION, correlation_id=m.mission_id)
    desk.catch_up()
    assert desk.reassign() == []  # nothing moves twice
    report = verify_dispatch(log.read_all())
    assert report.identical and report.decisions == 5 + 4, report.describe()


def test_a_changed_decision_is_a_divergence(log):
    desk = DispatchDesk(log)
    _goal(log, desk, "m1")
    records = log.read_all()
    k = next(i for i, r in enumerate(records) if isinstance(r.event, TaskAssigned))
    forged = dataclasses.replace(records[k].event, robot="amr_20")
    records[k] = records[k]._replace(event=forged)
    report = verify_dispatch(records)
    assert not report.identical
    assert "robot: expected 'amr_20'" in report.describe()


def test_a_goal_nobody_can_take_waits_unassigned_then_goes_to_the_first_robot_back(log):
    desk = DispatchDesk(log)
    for k in range(1, 21):
        _out_of_service(log, f"amr_{k:02d}")
    assert _goal(log, desk, "m1").robot == ""
    desk.catch_up()
    assert desk.reassign() == []
    log.append("world", [RobotServiceChanged("amr_07", True)], ANY_VERSION)
    desk.catch_up()
    (move,) = desk.reassign()
    assert (move.mission_id, move.previous_robot, move.robot, move.reason) == ("m1", "", "amr_07", "unassigned")


def test_a_goal_naming_its_robot_is_never_moved(log):
    desk = DispatchDesk(log)
    _goal(log, desk, "m1", robot="amr_05")
    _out_of_service(log, "amr_05")
    desk.catch_up()
    assert desk.reassign() == [] and _events(log, TaskAssigned) == []


def test_book_folds_the_same_whatever_the_batches(log):
    desk = DispatchDesk(log)
    for k in range(3):
        _goal(log, desk, f"m{k}")
    one, many = FleetBook(), FleetBook()
    one.fold(log.read_all())
    for r in log.read_all():
        many.fold([r])
    assert one.assign_goal("x", [ORDER]) == many.assign_goal("x", [ORDER])
    assert _events(log, TaskReassigned) == []


def test_queued_work_of_a_robot_whose_battery_falls_below_the_threshold_moves(log):
    desk = DispatchDesk(log)
    for robot in [f"amr_{k:02d}" for k in range(3, 21)]:
        _out_of_service(log, robot)
    log.append("world", [RobotServiceChanged("amr_02", False)], ANY_VERSION)
    assert [_goal(log, desk, f"m{k}").robot for k in range(2)] == ["amr_01", "amr_01"]
    log.append("world", [RobotServiceChanged("amr_02", True)], ANY_VERSION)
    log.append(
        "robot-amr_01",
        [ObservationRecorded("sim", "pose", {"robot": "amr_01", "x": 1.5, "y": 2.5, "theta": 0.0, "battery": 0.2})],
        ANY_VERSION,
    )
    desk.catch_up()
    moves = desk.reassign()
    assert [(m.mission_id, m.robot) for m in moves] == [("m0", "amr_02"), ("m1", "amr_02")]
    assert all(m.reason == "battery 0.200 below the threshold 0.250" for m in moves)
