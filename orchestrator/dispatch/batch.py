"""Many tasks at once: which robot does which, in what order, at least total travel (OR-Tools routing).

Each robot that may work is a vehicle starting where its queue ends; a task costs the
travel from where the robot was to the task's first pickup plus the task's own travel
(`travel.TaskRoute`); a vehicle costs its queued travel once it is used (queued work).
Constraints: at most `queue_limit` tasks a robot (with what it holds), and no more
travel than its battery above the threshold allows. A task no robot can take is left
unassigned. The search is deterministic: a cheapest-insertion start, then greedy
descent for at most `policy.search_solutions` solutions; no time limit, so the answer
does not depend on the machine's speed. `greedy_chained` is the baseline of the bench.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from ortools.constraint_solver import pywrapcp, routing_enums_pb2

from orchestrator.dispatch.assign import Assignment, DispatchPolicy, RobotCandidate, candidate_costs
from orchestrator.dispatch.travel import Point, TaskRoute, distance

_SCALE = 1000  # millimetres: the solver's costs are integers
#: Cost of leaving a task unassigned: more than any route in a warehouse (1000 km).
_UNASSIGNED = 10**9


@dataclass(frozen=True, slots=True)
class BatchResult:
    """Each task's assignment (task order as given) and every robot's route (task ids in order)."""

    assignments: list[Assignment]
    routes: dict[str, tuple[str, ...]]
    travel: float


def plan_batch(
    tasks: Mapping[str, TaskRoute],
    starts: Mapping[str, Point | None],
    robots: Sequence[RobotCandidate],
    policy: DispatchPolicy,
) -> BatchResult:
    """Assign and order `tasks` over `robots` (starting at `starts`) at least total travel (module docstring)."""
    ids = list(tasks)
    by_name = sorted(robots, key=lambda r: r.robot)
    first_leg = {t: _first_legs(tasks[t], starts) for t in ids}
    costs = {t: candidate_costs(first_leg[t], by_name, policy) for t in ids}
    vehicles = [
        r
        for r in by_name
        if starts.get(r.robot) is not None and r.queued_tasks < policy.queue_limit and _may(r, policy)
    ]
    if not ids or not vehicles:
        return BatchResult([Assignment(t, None, costs[t]) for t in ids], {}, 0.0)
    n, m = len(ids), len(vehicles)
    end = n + m
    exits: list[Point] = [tasks[t].exit for t in ids] + [starts[v.robot] for v in vehicles]  # type: ignore[misc]
    matrix = [[0] * (end + 1) for _ in range(end + 1)]
    for i in range(end):
        row = matrix[i]
        for j, t in enumerate(ids):
            if i != j:
                row[j] = round((distance(exits[i], tasks[t].entry) + tasks[t].internal) * _SCALE)
    manager = pywrapcp.RoutingIndexManager(end + 1, m, list(range(n, end)), [end] * m)
    routing = pywrapcp.RoutingModel(manager)
    arc = routing.RegisterTransitMatrix(matrix)
    routing.SetArcCostEvaluatorOfAllVehicles(arc)
    count = routing.RegisterUnaryTransitVector([1] * n + [0] * (m + 1))
    routing.AddDimensionWithVehicleCapacity(
        count, 0, [policy.queue_limit - v.queued_tasks for v in vehicles], True, "tasks"
    )
    reach = [max(0, round(_range(v, policy) * _SCALE)) for v in vehicles]
    routing.AddDimensionWithVehicleCapacity(arc, 0, reach, True, "travel")
    for k, v in enumerate(vehicles):
        routing.SetFixedCostOfVehicle(round(v.queued_travel * _SCALE), k)
    for j in range(n):
        routing.AddDisjunction([manager.NodeToIndex(j)], _UNASSIGNED)
    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PARALLEL_CHEAPEST_INSERTION
    params.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GREEDY_DESCENT
    params.solution_limit = policy.search_solutions
    solution = routing.SolveWithParameters(params)
    chosen: dict[str, str] = {}
    routes: dict[str, tuple[str, ...]] = {}
    total = 0.0
    if solution is not None:
        for k, v in enumerate(vehicles):
            index, seq = routing.Start(k), []
            while not routing.IsEnd(index):
                nxt = solution.Value(routing.NextVar(index))
                node = manager.IndexToNode(nxt)
                if node < n:
                    seq.append(ids[node])
                    total += matrix[manager.IndexToNode(index)][node] / _SCALE
                index = nxt
            if seq:
                routes[v.robot] = tuple(seq)
                chosen.update((t, v.robot) for t in seq)
    return BatchResult([Assignment(t, chosen.get(t), costs[t]) for t in ids], routes, total)


def greedy_chained(
    tasks: Mapping[str, TaskRoute],
    starts: Mapping[str, Point | None],
    robots: Sequence[RobotCandidate],
    policy: DispatchPolicy,
) -> BatchResult:
    """The baseline: each task in turn to the robot nearest its pickup (from where that robot's last
    task ended) among those still free (room in the queue, may work)."""
    by_name = sorted(robots, key=lambda r: r.robot)
    at = {r.robot: starts.get(r.robot) for r in by_name}
    room = {r.robot: policy.queue_limit - r.queued_tasks for r in by_name}
    routes: dict[str, list[str]] = {}
    out: list[Assignment] = []
    total = 0.0
    for t, route in tasks.items():
        costs = candidate_costs(_first_legs(route, at), by_name, policy)
        free = [r for r in by_name if room[r.robot] > 0 and at[r.robot] is not None and _may(r, policy)]
        best = min(free, key=lambda r: (distance(at[r.robot], route.entry), r.robot), default=None)  # type: ignore[arg-type]
        if best is None:
            out.append(Assignment(t, None, costs))
            continue
        total += distance(at[best.robot], route.entry) + route.internal  # type: ignore[arg-type]
        at[best.robot], room[best.robot] = route.exit, room[best.robot] - 1
        routes.setdefault(best.robot, []).append(t)
        out.append(Assignment(t, best.robot, costs))
    return BatchResult(out, {r: tuple(s) for r, s in routes.items()}, total)


def _first_legs(route: TaskRoute, starts: Mapping[str, Point | None]) -> dict[str, float | None]:
    """The task's travel for each robot were it the robot's next task."""
    return {r: None if p is None else distance(p, route.entry) + route.internal for r, p in starts.items()}


def _may(r: RobotCandidate, policy: DispatchPolicy) -> bool:
    return r.in_service and r.battery >= policy.battery_threshold


def _range(r: RobotCandidate, policy: DispatchPolicy) -> float:
    """Metres the robot may still travel for new tasks before its battery falls below the threshold."""
    return (r.battery - policy.battery_threshold) / policy.energy_per_metre - r.queued_travel


__all__ = ["BatchResult", "greedy_chained", "plan_batch"]
