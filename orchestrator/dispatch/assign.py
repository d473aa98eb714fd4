"""The assignment model: which in-service robot takes which task, as a min-cost flow on OR-Tools.

Tasks (a goal's orders, done by one robot) × robots. A pair's cost is the travel the
planner's estimate gives (world-model distances, `travel.py`) plus the work the robot
has queued, in millimetres; a pair is excluded, with its reason, when the robot is out
of service, its battery is below the policy's threshold, or the battery left after its
queue and the task would be. Each robot takes at most `queue_limit` tasks in all. This
is the model of a goal posted alone; many tasks at once are routed (`batch.py`).
It is a pure function of its arguments (integer costs, inputs in name order): the
same inputs give the same assignment on every machine. It reads no log (`book.py`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from ortools.graph.python import min_cost_flow

#: Costs are integral for the solver: millimetres of travel.
_SCALE = 1000


@dataclass(frozen=True, slots=True)
class DispatchPolicy:
    """The dispatcher's limits (defaults from the simulator's robot model: `sim.robot.RobotParams`,
    `sim.driver.LOW_BATTERY`)."""

    #: A robot below this battery fraction takes no work, and its queue is moved.
    battery_threshold: float = 0.25
    #: Battery fraction a metre of travel costs (drain per metre plus per second at 1 m/s).
    energy_per_metre: float = 0.00055
    #: Most tasks one robot may hold (running and queued).
    queue_limit: int = 10
    #: Solutions the batch model's local search may visit (`batch.py`): a bound on work, not on time.
    search_solutions: int = 300

    def payload(self) -> dict[str, float | int]:
        return {
            "battery_threshold": self.battery_threshold,
            "energy_per_metre": self.energy_per_metre,
            "queue_limit": self.queue_limit,
            "search_solutions": self.search_solutions,
        }

    @classmethod
    def from_payload(cls, p: Mapping[str, float | int]) -> DispatchPolicy:
        return cls(
            float(p["battery_threshold"]),
            float(p["energy_per_metre"]),
            int(p["queue_limit"]),
            int(p.get("search_solutions", 300)),
        )


@dataclass(frozen=True, slots=True)
class RobotCandidate:
    """A robot as the dispatcher sees it: service, battery, and the work it holds."""

    robot: str
    in_service: bool
    battery: float
    #: Estimated travel (m) of the tasks it holds, running and queued.
    queued_travel: float = 0.0
    queued_tasks: int = 0


@dataclass(frozen=True, slots=True)
class CandidateCost:
    """One (task, robot) pair: its cost, or why the robot was excluded ("" when it was not)."""

    robot: str
    travel: float
    queued: float
    cost: float
    excluded: str = ""

    def payload(self) -> dict[str, object]:
        return {
            "robot": self.robot,
            "travel": round(self.travel, 3),
            "queued": round(self.queued, 3),
            "cost": round(self.cost, 3),
            "excluded": self.excluded,
        }


@dataclass(frozen=True, slots=True)
class Assignment:
    """The robot a task went to (None: every robot was excluded) and every candidate's cost."""

    task: str
    robot: str | None
    candidates: tuple[CandidateCost, ...]


def candidate_costs(
    travel: Mapping[str, float | None], robots: Sequence[RobotCandidate], policy: DispatchPolicy
) -> tuple[CandidateCost, ...]:
    """Each robot's cost for a task whose travel from each robot is `travel` (None: it cannot be reached)."""
    out: list[CandidateCost] = []
    for r in sorted(robots, key=lambda c: c.robot):
        metres = travel.get(r.robot)
        queued = r.queued_travel
        if metres is None:
            out.append(CandidateCost(r.robot, 0.0, queued, 0.0, "no route to the task in the world model"))
            continue
        cost = metres + queued
        reason = ""
        if not r.in_service:
            reason = "out of service"
        elif r.battery < policy.battery_threshold:
            reason = f"battery {r.battery:.3f} below the threshold {policy.battery_threshold:.3f}"
        elif r.battery - (queued + metres) * policy.energy_per_metre < policy.battery_threshold:
            left = r.battery - (queued + metres) * policy.energy_per_metre
            reason = (
                f"battery after its queue and this task {left:.3f} below the threshold {policy.battery_threshold:.3f}"
            )
        elif r.queued_tasks >= policy.queue_limit:
            reason = f"queue full ({r.queued_tasks} of {policy.queue_limit} tasks)"
        out.append(CandidateCost(r.robot, metres, queued, cost, reason))
    return tuple(out)


def assign(
    tasks: Sequence[str],
    travel: Mapping[str, Mapping[str, float | None]],
    robots: Sequence[RobotCandidate],
    policy: DispatchPolicy,
) -> list[Assignment]:
    """Assign `tasks` (in the order given) to `robots` at least total cost, each robot within its queue limit.

    `travel[task][robot]` is the estimated travel (m) of the task done by that robot. As many
    tasks as the robots' room allows are assigned; a task left over gets robot None.
    """
    by_name = sorted(robots, key=lambda c: c.robot)
    costs = {t: candidate_costs(travel[t], by_name, policy) for t in tasks}
    flow = min_cost_flow.SimpleMinCostFlow()
    source, sink = 0, 1
    task_node = {t: 2 + i for i, t in enumerate(tasks)}
    robot_node = {r.robot: 2 + len(tasks) + j for j, r in enumerate(by_name)}
    arcs: dict[int, tuple[str, str]] = {}
    for t in tasks:
        flow.add_arc_with_capacity_and_unit_cost(source, task_node[t], 1, 0)
        for c in costs[t]:
            if not c.excluded:
                arc = flow.add_arc_with_capacity_and_unit_cost(
                    task_node[t], robot_node[c.robot], 1, round(c.cost * _SCALE)
                )
                arcs[arc] = (t, c.robot)
    for r in by_name:
        room = max(0, policy.queue_limit - r.queued_tasks)
        if room:
            flow.add_arc_with_capacity_and_unit_cost(robot_node[r.robot], sink, room, 0)
    chosen: dict[str, str] = {}
    if arcs:
        # As much flow as fits (tasks beyond the fleet's room stay unassigned), at least cost.
        flow.set_node_supply(source, len(tasks))
        flow.set_node_supply(sink, -len(tasks))
        status = flow.solve_max_flow_with_min_cost()
        if status != flow.OPTIMAL:
            raise RuntimeError(f"the assignment model was not solved (OR-Tools status {status})")
        for arc, (t, robot) in arcs.items():
            if flow.flow(arc) > 0:
                chosen[t] = robot
    return [Assignment(t, chosen.get(t), costs[t]) for t in tasks]


__all__ = [
    "Assignment",
    "CandidateCost",
    "DispatchPolicy",
    "RobotCandidate",
    "assign",
    "candidate_costs",
]
