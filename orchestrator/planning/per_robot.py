"""Split a multi-robot task into one single-robot task per robot, plan each, concatenate.

Deliveries are assigned greedily and deterministically: in order (HighPriority first,
then by component name) each goes to the robot whose route so far plus the detour
(to the pickup, then to the destination) is shortest by road; ties by robot name.
Robots never share a component, so the concatenated plan is valid for the whole
task and its BT runs the robots in parallel branches. A priority across robots
cannot be planned robot by robot (a LowPriority unload waits on another robot's
delivery), so a task with a HighPriority/LowPriority mix and several robots is
passed whole to the inner planner; its BT keeps the order (`orderings.py`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import networkx as nx

from orchestrator.planning.outcomes import (
    NoPlanFound,
    PlanFound,
    Planner,
    PlannerFailure,
    PlanningTimeout,
    PlanOutcome,
)
from orchestrator.planning.problem import Delivery, PlanningTask, build_task, road_graph
from orchestrator.planning.world import HIGH_PRIORITY, Order, WorldState


def assign_deliveries(world: WorldState, deliveries: tuple[Delivery, ...]) -> dict[str, list[Delivery]]:
    """Robot name -> its deliveries, by the greedy rule of the module docstring."""
    distance = dict(nx.all_pairs_dijkstra_path_length(road_graph(world), weight="length"))
    robots = sorted(world.robots, key=lambda r: r.name)
    position = {r.name: r.location for r in robots}
    route = {r.name: 0.0 for r in robots}
    assigned: dict[str, list[Delivery]] = {r.name: [] for r in robots}
    carrier = {r.carrying: r.name for r in robots if r.carrying}
    where = {c.name: c.location for c in world.components}
    ordered = sorted(deliveries, key=lambda d: (d.priority != HIGH_PRIORITY, d.component))
    for d in ordered:
        if d.component in carrier:
            robot = carrier[d.component]
            detour = distance[position[robot]].get(d.destination, math.inf)
        else:
            pickup = where[d.component]
            best: tuple[float, str] | None = None
            for r in robots:
                cost = distance[position[r.name]].get(pickup, math.inf) + distance[pickup].get(d.destination, math.inf)
                key = (route[r.name] + cost, r.name)
                if best is None or key < best:
                    best = key
            assert best is not None
            robot = best[1]
            detour = best[0] - route[robot]
        assigned[robot].append(d)
        if math.isfinite(detour):
            route[robot] += detour
            position[robot] = d.destination
    return assigned


def robot_world(world: WorldState, robot: str, deliveries: list[Delivery]) -> WorldState:
    """The world as one robot sees its share: only it, and only its components."""
    mine = {d.component for d in deliveries}
    the_robot = next(r for r in world.robots if r.name == robot)
    if the_robot.carrying:
        mine.add(the_robot.carrying)
    return replace(
        world,
        robots=(the_robot,),
        components=tuple(c for c in world.components if c.name in mine),
        orders=tuple(
            Order(f"{d.order_id}.{d.component}", d.destination, component=d.component, priority=d.priority)
            for d in deliveries
        ),
        name=f"{world.name}_{robot}",
    )


@dataclass(frozen=True, slots=True)
class PerRobot:
    """Plan each robot's share with `inner` and concatenate the plans, robot by robot."""

    inner: Planner

    @property
    def name(self) -> str:
        return f"per-robot({self.inner.name})"

    def plan(self, task: PlanningTask, time_limit: float = 60.0, memory_limit_mb: int = 2048) -> PlanOutcome:
        """One inner run per robot, each with the time the earlier ones left."""
        world = task.world
        priorities = {d.priority for d in task.deliveries}
        if len(world.robots) < 2 or len(priorities) > 1:
            return _renamed(self.inner.plan(task, time_limit, memory_limit_mb), self.name, task.input_hash)
        shares = assign_deliveries(world, task.deliveries)
        actions: list[tuple[str, ...]] = []
        cost = wall = 0.0
        version = ""
        for robot in sorted(shares):
            sub = build_task(robot_world(world, robot, shares[robot]), task.domain_file, moves=task.moves)
            left = time_limit - wall
            if left <= 0:
                return PlanningTimeout(self.name, float(time_limit), task.input_hash)
            outcome = self.inner.plan(sub, left, memory_limit_mb)
            if not isinstance(outcome, PlanFound):
                return _renamed(outcome, self.name, task.input_hash, robot)
            actions.extend(outcome.actions)
            cost += outcome.cost
            wall += outcome.wall_time
            version = outcome.planner_version
        return PlanFound(tuple(actions), cost, self.name, version, round(wall, 6), task.input_hash)


def _renamed(outcome: PlanOutcome, name: str, digest: str, robot: str | None = None) -> PlanOutcome:
    """The inner outcome under this planner's name and the whole task's input hash."""
    prefix = f"robot {robot}: " if robot else ""
    if isinstance(outcome, PlanFound):
        return replace(outcome, planner=name, input_hash=digest)
    if isinstance(outcome, NoPlanFound):
        return replace(outcome, planner=name, input_hash=digest, reason=prefix + outcome.reason)
    if isinstance(outcome, PlanningTimeout):
        return replace(outcome, planner=name, input_hash=digest)
    assert isinstance(outcome, PlannerFailure)
    return replace(outcome, planner=name, input_hash=digest, detail=prefix + outcome.detail)
