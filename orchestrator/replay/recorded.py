"""A robot adapter and a planner that answer from a recorded mission log, for replay.

`RecordedAdapter` implements `orchestrator.robot.SteppedAdapter`: its clock
advances by the same float steps the simulator's does, and `poll` returns an
action's recorded result from the tick it was recorded at (RUNNING before).
`RecordedPlanner` returns the recorded planner outcomes in order; asked about a
different task (another input hash) it answers with that hash, so the replayed
event differs from the recorded one where the question changed. Neither simulates
or plans anything: a replay re-derives decisions, not the world.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from orchestrator.events import (
    ActionFinished,
    Event,
    GlobalRecoveryPerformed,
    ObservationRecorded,
    PlannerCrashed,
    PlanningTimedOut,
    PlanNotFound,
    PlanProduced,
)
from orchestrator.planning import NoPlanFound, PlanFound, PlannerFailure, PlanningTimeout, PlanOutcome
from orchestrator.planning.problem import PlanningTask
from orchestrator.robot import (
    ACTION_PORTS,
    SOFTWARE_ERROR,
    ActionHandle,
    ActionRejected,
    ActionResult,
    ActionStatus,
    RobotState,
    check_action,
)
from orchestrator.store import RecordedEvent

#: The planner name of the mission's own plan repair (nodes.REPAIR_PLANNER): a decision, not an input.
REPAIR_PLANNER = "amrorch-plan-repair"
#: ActionFinished.detail of an action the mission halted while it ran (plan_nodes.action_halted).
HALTED_BY_MISSION = "halted by the mission"
_EPS = 1e-9
_RUNNING = ActionResult(ActionStatus.RUNNING)


@dataclass(frozen=True, slots=True)
class _Result:
    at: float
    status: ActionStatus
    failure_kind: str | None
    detail: str


class RecordedAdapter:
    """SteppedAdapter over one robot's recorded action results (see module docstring).

    Each start takes the next recorded result of the same action and arguments. Two
    recorded results are the mission's own doing and are re-created, not returned: a
    HALTED "halted by the mission" (poll reads RUNNING until the node halts it) and a
    SoftwareError in the tick of the start (the robot refused the call: start raises).
    """

    def __init__(
        self, robot: str, decisions: Iterable[RecordedEvent], poses: Iterable[tuple[float, Event]] = ()
    ) -> None:
        """`poses`: the robot's recorded reports as (sim time, event); its pose reports answer robot_state."""
        self.robot = robot
        self._now = 0.0
        self._queues: dict[tuple[str, ...], deque[_Result]] = {}
        for r in decisions:
            event = r.event
            if isinstance(event, ActionFinished):
                key = (event.action, *event.args)
                result = _Result(r.sim_time or 0.0, ActionStatus(event.status), event.failure_kind, event.detail)
            elif isinstance(event, GlobalRecoveryPerformed):
                status = ActionStatus(event.status)
                key = (event.action,)
                # The event keeps only the status; the taxonomy demands some kind for a failure.
                result = _Result(
                    r.sim_time or 0.0, status, SOFTWARE_ERROR if status is ActionStatus.FAILURE else None, ""
                )
            else:
                continue
            self._queues.setdefault(key, deque()).append(result)
        self._poses = [
            (at, event.data) for at, event in poses if isinstance(event, ObservationRecorded) and event.kind == "pose"
        ]
        self._handles: dict[int, _Result | None] = {}
        self._halted: set[int] = set()
        self._next_id = 1
        #: Clock readings and robot calls, but for polls of actions still running (settled.py reads it).
        self.reads = 0
        #: The earliest sim time at which an action polled RUNNING since it was last reset has its result.
        self.settles_at = math.inf

    # -- clock -------------------------------------------------------------------------

    def now(self) -> float:
        self.reads += 1
        return self._now

    def polls_unchanged(self) -> bool:
        """Whether every action polled RUNNING since `settles_at` was reset would still poll RUNNING now."""
        return self.settles_at > self._now + _EPS

    def advance(self, dt: float) -> float:
        if not dt >= 0:
            raise ValueError(f"advance needs dt >= 0, got {dt}")
        t = self._now + dt  # run_until inlined: a replay advances once per tick, settled or not
        if t > self._now:
            self._now = float(t)
        return self._now

    def run_until(self, t: float) -> float:
        if t > self._now:  # the same float arithmetic as sim.kernel, so times match bit for bit
            self._now = float(t)
        return self._now

    # -- robot -------------------------------------------------------------------------

    def robots(self) -> tuple[str, ...]:
        return (self.robot,)

    def robot_state(self, robot: str) -> RobotState:
        """The last recorded pose at or before now (what it carries is not in pose reports)."""
        self.reads += 1
        if robot != self.robot:
            raise ActionRejected(f"unknown robot {robot!r} (known: {self.robot})")
        seen = [data for at, data in self._poses if at <= self._now + _EPS]
        if not seen:
            raise ActionRejected(f"no pose of {robot!r} recorded up to sim time {self._now:.2f}")
        d = seen[-1]
        return RobotState(
            robot,
            float(d["x"]),
            float(d["y"]),
            float(d["theta"]),
            float(d.get("battery", 1.0)),
            bool(d.get("docked", False)),
            bool(d.get("localised", True)),
        )

    def start(self, action: str, args: Mapping[str, str]) -> ActionHandle:
        self.reads += 1
        ordered = check_action(action, args)
        values = dict(ordered)
        # Keyed as the recorded events name them: plan actions with their port values, recoveries by name.
        key = (action, *(values[p] for p in ACTION_PORTS[action])) if action in ACTION_PORTS else (action,)
        queue = self._queues.get(key)
        result = queue.popleft() if queue else None
        if (
            result is not None
            and result.status is ActionStatus.FAILURE
            and result.failure_kind == SOFTWARE_ERROR
            and abs(result.at - self._now) < _EPS
        ):
            # A result in the tick of the start: the robot refused the call (plan_nodes.action_start).
            raise ActionRejected(result.detail)
        handle = ActionHandle(self._next_id, values["r"], action, ordered)
        self._next_id += 1
        self._handles[handle.id] = result
        return handle

    def poll(self, handle: ActionHandle) -> ActionResult:
        if handle.id not in self._handles:
            raise ActionRejected(f"handle {handle.id} was not issued by this adapter")
        if handle.id in self._halted:
            self.reads += 1
            return ActionResult(ActionStatus.HALTED, None, "halted")
        result = self._handles[handle.id]
        if result is None:
            return _RUNNING  # no result recorded: it runs until halted
        if result.at > self._now + _EPS:
            self.settles_at = min(self.settles_at, result.at)
            return _RUNNING
        if result.status is ActionStatus.HALTED and result.detail == HALTED_BY_MISSION:
            return _RUNNING  # the node itself wrote that result on halt
        self.reads += 1
        return ActionResult(result.status, result.failure_kind, result.detail)

    def halt(self, handle: ActionHandle) -> None:
        self.reads += 1
        self._halted.add(handle.id)

    def relocalise(self, robot: str) -> ActionHandle:
        return self.start("relocalise", {"r": robot})

    def back_up_and_clear(self, robot: str) -> ActionHandle:
        return self.start("back_up_and_clear", {"r": robot})

    def restart_software(self, robot: str) -> ActionHandle:
        return self.start("restart_software", {"r": robot})


def planner_outcome(event: Event) -> PlanOutcome | None:
    """The planner outcome a recorded event holds (None: not a planner's output)."""
    if isinstance(event, PlanProduced) and event.planner != REPAIR_PLANNER:
        return PlanFound(
            event.actions, event.cost, event.planner, event.planner_version, event.wall_time, event.input_hash
        )
    if isinstance(event, PlanNotFound):
        return NoPlanFound(event.planner, event.reason, event.input_hash, event.wall_time)
    if isinstance(event, PlanningTimedOut):
        return PlanningTimeout(event.planner, event.time_limit, event.input_hash)
    if isinstance(event, PlannerCrashed) and event.input_hash:  # no hash: the task was never built
        return PlannerFailure(event.planner, event.exit_code, event.detail, event.input_hash)
    return None


class RecordedPlanner:
    """Planner returning the recorded outcomes in order (see module docstring)."""

    def __init__(self, decisions: Iterable[RecordedEvent]) -> None:
        events = [r.event for r in decisions]
        self._outcomes = deque(o for o in map(planner_outcome, events) if o is not None)
        crashed = [e.planner for e in events if isinstance(e, PlannerCrashed) and not e.input_hash]
        self.name = crashed[0] if crashed else "recorded"

    @property
    def remaining(self) -> int:
        """Recorded outcomes not handed out yet."""
        return len(self._outcomes)

    def plan(self, task: PlanningTask, time_limit: float = 60.0, memory_limit_mb: int = 2048) -> PlanOutcome:
        asked = task.input_hash
        if not self._outcomes:
            return PlannerFailure(self.name, 0, "replay: the log records no further planner run", asked)
        outcome = self._outcomes.popleft()
        if outcome.input_hash == asked:
            return outcome
        if isinstance(outcome, PlanFound):
            return PlanFound(
                outcome.actions, outcome.cost, outcome.planner, outcome.planner_version, outcome.wall_time, asked
            )
        return PlannerFailure(outcome.planner, 0, "replay: the planner was asked another task", asked)


__all__ = ["HALTED_BY_MISSION", "REPAIR_PLANNER", "RecordedAdapter", "RecordedPlanner", "planner_outcome"]
