"""The dispatcher's view of the fleet, folded from the log: robots' service, battery and place; missions' robots and queues.

`FleetBook.fold(records)` takes decoded records in position order. Its decisions are
pure functions of what it has folded: `assign_goal` (a goal named without a robot ->
`TaskAssigned`) and `reassignments` (missions not yet started on a robot that may not
work -> `TaskReassigned`), each naming the position it read to, so replay re-derives
them from the same prefix (`dispatch.verify`). It writes nothing.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from orchestrator.dispatch.assign import DispatchPolicy, RobotCandidate, assign
from orchestrator.dispatch.batch import plan_batch
from orchestrator.dispatch.travel import Point, TravelMap, task_route
from orchestrator.errors import ConfigurationError
from orchestrator.events import (
    GoalAccepted,
    ObservationRecorded,
    OrderAdded,
    RobotServiceChanged,
    RobotStatusChanged,
    TaskAssigned,
    TaskReassigned,
)
from orchestrator.knowledge.world import WorldModel
from orchestrator.store import RecordedEvent
from orchestrator.vocabulary import END_EVENT_TYPES, mission_of_stream, robot_of_stream, world_model_stream

#: The agent status of a robot that may take no mission (Table 1; `mission/nodes.py` writes it).
NON_CANDIDATE = "NonCandidateForMission"
CANDIDATE = "CandidateForMission"
#: Mission events that mean its robot has begun it: from then on it is never moved.
_STARTED = frozenset({"TreeTicked", "ActionStarted", "PlanProduced", "TreeDispatched"})


@dataclass(slots=True)
class MissionEntry:
    """One mission as the dispatcher knows it."""

    mission_id: str
    goal_position: int
    robot: str
    orders: list[dict[str, Any]]
    dispatched: bool = False
    started: bool = False
    finished: bool = False


@dataclass(slots=True)
class RobotEntry:
    name: str
    in_service: bool = True
    battery: float = 1.0
    why_out: str = ""


@dataclass
class FleetBook:
    """See the module docstring."""

    policy: DispatchPolicy = field(default_factory=DispatchPolicy)
    world: WorldModel = field(default_factory=WorldModel)
    position: int = 0
    robots: dict[str, RobotEntry] = field(default_factory=dict)
    missions: dict[str, MissionEntry] = field(default_factory=dict)
    _travel: TravelMap | None = None

    # -- folding ---------------------------------------------------------------------

    def fold(self, records: Iterable[RecordedEvent]) -> None:
        """Take in records after `position`, in position order (records at or before it are skipped)."""
        for r in records:
            if r.position <= self.position:
                continue
            self.position = r.position
            event = r.event
            if world_model_stream(r.stream_id):
                self.world.apply(event, r.position)
                if r.event_type in ("WorldLoaded", "InventoryChanged"):
                    self._travel = None
            robot = robot_of_stream(r.stream_id)
            if robot is not None:
                self._robot(robot)
                if isinstance(event, ObservationRecorded) and event.kind == "pose":
                    battery = event.data.get("battery")
                    if isinstance(battery, int | float):
                        self.robots[robot].battery = float(battery)
            if isinstance(event, RobotStatusChanged):
                entry = self._robot(event.robot)
                entry.in_service = event.status != NON_CANDIDATE
                entry.why_out = "" if entry.in_service else (event.reason or event.status)
            elif isinstance(event, RobotServiceChanged):
                entry = self._robot(event.robot)
                entry.in_service = event.in_service
                entry.why_out = "" if event.in_service else (event.reason or "taken out of service")
            mission_id = mission_of_stream(r.stream_id)
            if mission_id is None:
                continue
            if isinstance(event, GoalAccepted):
                self.missions[mission_id] = MissionEntry(
                    mission_id, r.position, event.robot, [dict(o) for o in event.orders], dispatched=not event.robot
                )
                continue
            entry = self.missions.get(mission_id)
            if entry is None:
                continue
            if isinstance(event, TaskAssigned | TaskReassigned):
                entry.robot = event.robot
            elif isinstance(event, OrderAdded):
                entry.orders.append(dict(event.order))
            elif r.event_type in END_EVENT_TYPES:
                entry.finished = True
            elif r.event_type in _STARTED:
                entry.started = True

    def _robot(self, name: str) -> RobotEntry:
        entry = self.robots.get(name)
        if entry is None:
            entry = self.robots[name] = RobotEntry(name)
        return entry

    def known_robots(self) -> list[str]:
        """Robots of the world model and every robot the log has reported on, by name."""
        rows = self.world.query("SELECT ?r WHERE { ?r a cora:Robot }")
        names = {str(row["r"]).rsplit("#", 1)[-1] for row in rows}
        return sorted(names | set(self.robots))

    # -- the fleet's state --------------------------------------------------------------

    def travel_map(self) -> TravelMap:
        if self._travel is None:
            self._travel = TravelMap.of(self.world)
        return self._travel

    def queue(self, robot: str, missions: Mapping[str, MissionEntry] | None = None) -> list[MissionEntry]:
        """The unfinished missions the robot holds, in goal order (the first is the one it runs)."""
        missions = self.missions if missions is None else missions
        held = [m for m in missions.values() if m.robot == robot and not m.finished]
        return sorted(held, key=lambda m: m.goal_position)

    def reserved(self, missions: Mapping[str, MissionEntry] | None = None) -> set[str]:
        """Components named by an unfinished mission's orders: no other mission is sent for them."""
        missions = self.missions if missions is None else missions
        return {
            str(o["component"]) for m in missions.values() if not m.finished for o in m.orders if o.get("component")
        }

    def _start_and_queued(
        self, robot: str, missions: Mapping[str, MissionEntry], travel: TravelMap
    ) -> tuple[Point | None, float, int]:
        """Where the robot starts its next task (the end of its queue), the queue's travel, its length."""
        try:
            at: Point | None = self.world.coordinates(robot)
        except ConfigurationError:  # a robot the world model has no place for: it cannot be sent
            at = None
        total, count = 0.0, 0
        for m in self.queue(robot, missions):
            count += 1
            if at is None:
                continue
            done = travel.estimate(at, m.orders)
            if done is not None:
                total += done[0]
                at = done[1]
        return at, total, count

    def candidates(
        self, orders: Sequence[Mapping[str, Any]], missions: Mapping[str, MissionEntry] | None = None
    ) -> tuple[list[RobotCandidate], dict[str, float | None]]:
        """Every robot as a candidate for a task of `orders`, and that task's travel from each."""
        missions = self.missions if missions is None else missions
        travel = self.travel_map()
        reserved = self.reserved(missions)
        out: list[RobotCandidate] = []
        metres: dict[str, float | None] = {}
        for name in self.known_robots():
            entry = self.robots.get(name) or RobotEntry(name)
            at, queued, count = self._start_and_queued(name, missions, travel)
            out.append(RobotCandidate(name, entry.in_service, entry.battery, queued, count))
            done = None if at is None else travel.estimate(at, orders, reserved)
            metres[name] = None if done is None else done[0]
        return out, metres

    # -- decisions ----------------------------------------------------------------------

    def assign_goal(self, mission_id: str, orders: Sequence[Mapping[str, Any]]) -> TaskAssigned:
        """The robot a new goal of `orders` goes to (see `dispatch.assign`), decided on what was folded."""
        robots, travel = self.candidates(orders)
        (choice,) = assign([mission_id], {mission_id: travel}, robots, self.policy)
        return TaskAssigned(
            mission_id,
            choice.robot or "",
            tuple(c.payload() for c in choice.candidates),
            self.position,
            self.policy.payload(),
        )

    def robot_in_service(self, robot: str) -> bool:
        entry = self.robots.get(robot)
        return entry is None or entry.in_service

    def may_work(self, robot: str) -> str:
        """Why `robot` may take no work now ("" when it may)."""
        entry = self.robots.get(robot)
        if entry is None:
            return ""
        if not entry.in_service:
            return f"out of service ({entry.why_out})"
        if entry.battery < self.policy.battery_threshold:
            return f"battery {entry.battery:.3f} below the threshold {self.policy.battery_threshold:.3f}"
        return ""

    def reassignments(self) -> list[TaskReassigned]:
        """Every dispatched mission not yet started whose robot may not work (or that has none), routed
        together over the robots that may (`batch.plan_batch`); a mission no robot can take stays."""
        movable: dict[str, str] = {}
        for entry in sorted(self.missions.values(), key=lambda m: m.goal_position):
            if entry.finished or entry.started or not entry.dispatched:
                continue
            why = "unassigned" if not entry.robot else self.may_work(entry.robot)
            if why:
                movable[entry.mission_id] = why
        if not movable:
            return []
        staying = {k: v for k, v in self.missions.items() if k not in movable}
        travel = self.travel_map()
        reserved = self.reserved(staying)
        tasks = {}
        for mission_id in movable:
            route = task_route(travel, self.missions[mission_id].orders, reserved)
            if route is not None:
                tasks[mission_id] = route
        robots, starts = [], {}
        for name in self.known_robots():
            entry = self.robots.get(name) or RobotEntry(name)
            at, queued, count = self._start_and_queued(name, staying, travel)
            robots.append(RobotCandidate(name, entry.in_service, entry.battery, queued, count))
            starts[name] = at
        result = plan_batch(tasks, starts, robots, self.policy)
        out: list[TaskReassigned] = []
        for a in result.assignments:
            entry = self.missions[a.task]
            if a.robot is None or a.robot == entry.robot:
                continue
            out.append(
                TaskReassigned(
                    a.task,
                    entry.robot,
                    a.robot,
                    movable[a.task],
                    tuple(c.payload() for c in a.candidates),
                    self.position,
                    self.policy.payload(),
                )
            )
        return out


__all__ = ["CANDIDATE", "NON_CANDIDATE", "FleetBook", "MissionEntry", "RobotEntry"]
