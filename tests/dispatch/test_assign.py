"""The assignment model: least total cost within queue limits, every exclusion with its reason."""

from __future__ import annotations

from orchestrator.dispatch.assign import DispatchPolicy, RobotCandidate, assign

POLICY = DispatchPolicy(battery_threshold=0.25, energy_per_metre=0.001, queue_limit=1)


def _robots(*names: str, **changes) -> list[RobotCandidate]:
    return [changes.get(n, RobotCandidate(n, True, 1.0)) for n in names]


def test_assignment_takes_the_least_total_cost_not_the_nearest_first():
    travel = {"t1": {"a": 1.0, "b": 2.0}, "t2": {"a": 2.0, "b": 100.0}}
    best = assign(["t1", "t2"], travel, _robots("a", "b"), POLICY)
    assert [(a.task, a.robot) for a in best] == [("t1", "b"), ("t2", "a")]


def test_every_exclusion_is_recorded_with_its_reason_and_never_chosen():
    robots = [
        RobotCandidate("down", False, 1.0),
        RobotCandidate("flat", True, 0.2),
        RobotCandidate("far", True, 0.3),
        RobotCandidate("full", True, 1.0, queued_travel=1.0, queued_tasks=1),
        RobotCandidate("lost", True, 1.0),
        RobotCandidate("ok", True, 1.0),
    ]
    travel = {"t": {"down": 1.0, "flat": 1.0, "far": 100.0, "full": 1.0, "lost": None, "ok": 50.0}}
    (only,) = assign(["t"], travel, robots, POLICY)
    reasons = {c.robot: c.excluded for c in only.candidates}
    assert only.robot == "ok"
    assert reasons["down"] == "out of service"
    assert reasons["flat"].startswith("battery 0.200 below the threshold 0.250")
    assert reasons["far"].startswith("battery after its queue and this task 0.200")
    assert reasons["full"] == "queue full (1 of 1 tasks)"
    assert reasons["lost"] == "no route to the task in the world model"
    assert reasons["ok"] == ""
    assert [c.robot for c in only.candidates] == sorted(reasons)


def test_queued_work_counts_in_the_cost():
    policy = DispatchPolicy(queue_limit=5)
    robots = [RobotCandidate("busy", True, 1.0, queued_travel=30.0, queued_tasks=2), RobotCandidate("idle", True, 1.0)]
    (a,) = assign(["t"], {"t": {"busy": 5.0, "idle": 20.0}}, robots, policy)
    assert a.robot == "idle"
    costs = {c.robot: c.cost for c in a.candidates}
    assert costs == {"busy": 35.0, "idle": 20.0}


def test_tasks_beyond_the_fleets_room_stay_unassigned():
    travel = {t: {"a": 1.0} for t in ("t1", "t2")}
    out = assign(["t1", "t2"], travel, _robots("a"), POLICY)
    assert sorted(a.robot for a in out if a.robot) == ["a"]
    assert [a.robot for a in out].count(None) == 1


def test_no_robot_at_all_leaves_the_task_unassigned():
    (a,) = assign(["t"], {"t": {"a": 1.0}}, [RobotCandidate("a", False, 1.0)], POLICY)
    assert a.robot is None and a.candidates[0].excluded == "out of service"


def test_same_inputs_same_assignment():
    travel = {f"t{i}": {f"r{j}": float((i * 7 + j * 3) % 11) for j in range(5)} for i in range(12)}
    robots = _robots(*(f"r{j}" for j in range(5)))
    policy = DispatchPolicy(queue_limit=3)
    first = assign(list(travel), travel, robots, policy)
    assert all(assign(list(travel), travel, list(reversed(robots)), policy) == first for _ in range(3))
