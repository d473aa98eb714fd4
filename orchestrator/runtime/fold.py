"""Re-derive a mission from the log: how a worker takes a mission over, and how replay verifies one.

A mission's state is a fold of the log (`orchestrator.runtime.driver`): its world
model folded to its first recorded tick's `inputs_through`, what arrived for it
since its goal, and then each recorded tick (TreeTicked) run again at its sim time
after taking in the log up to that tick's `inputs_through`. What a re-run tick
decides is compared with what the log recorded in the same transaction; the first
difference is a `Divergence`. Ticks the log only counts changed nothing and are
not run. Nothing is simulated and nothing is written: the robots' reports are
inputs, and planner questions get their recorded answers (`RecordedPlanner`),
then the live planner's once the recorded ones are used up.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

from orchestrator.errors import OrchestratorError
from orchestrator.events import GoalAccepted, PolicyConfigured, TreeTicked, event_payload
from orchestrator.knowledge.rules import RecoveryRules
from orchestrator.knowledge.world import WorldModel
from orchestrator.mission.state import MissionOrder
from orchestrator.planning import Planner
from orchestrator.planning.outcomes import PlanOutcome
from orchestrator.planning.problem import PlanningTask
from orchestrator.runtime.divergence import Divergence, comparable
from orchestrator.runtime.driver import MissionDriver, TickOutput
from orchestrator.runtime.recorded import RecordedPlanner
from orchestrator.store import RecordedEvent
from orchestrator.vocabulary import (
    DISPATCH_EVENT_TYPES,
    END_EVENT_TYPES,
    WORLD_STREAM,
    is_input,
    mission_stream,
    robot_stream,
)

_EPS = 1e-9


class NotFoldable(OrchestratorError):
    """A mission whose log this runtime cannot re-derive (recorded before ticks named their inputs)."""


@dataclass(frozen=True, slots=True)
class RecordedTick:
    """One recorded tick: its TreeTicked record and the decisions written in the same transaction."""

    ticked: RecordedEvent
    decisions: tuple[RecordedEvent, ...]

    @property
    def inputs_through(self) -> int:
        event = self.ticked.event
        assert isinstance(event, TreeTicked)
        return event.inputs_through


@dataclass
class MissionLog:
    """What the log holds of one mission: its goal and policy, and its recorded ticks in order."""

    mission_id: str
    robot: str
    goal_position: int
    policy: PolicyConfigured
    orders: tuple[MissionOrder, ...]
    ticks: list[RecordedTick] = field(default_factory=list)
    #: Decisions after the last recorded tick (a log cut mid-transaction never holds any).
    trailing: list[RecordedEvent] = field(default_factory=list)

    @property
    def finished(self) -> bool:
        return any(r.event_type in END_EVENT_TYPES for t in self.ticks for r in t.decisions)

    @property
    def decisions(self) -> list[RecordedEvent]:
        """Every decision of the mission, in position order (TreeTicked included)."""
        return [r for t in self.ticks for r in (*t.decisions, t.ticked)]


def mission_log(records: Sequence[RecordedEvent], mission_id: str) -> MissionLog:
    """Split the log (decoded, in position order) into one mission's goal, policy and recorded ticks.

    Raises OrchestratorError for a mission the log does not hold, NotFoldable for one recorded by
    a runner whose ticks did not name their inputs.
    """
    stream = mission_stream(mission_id)
    own = [r for r in records if r.stream_id == stream or r.correlation_id == mission_id]
    if not own:
        raise OrchestratorError(f"no mission {mission_id!r} in the log")
    goal = next((r for r in own if isinstance(r.event, GoalAccepted)), None)
    policy = next((r.event for r in own if isinstance(r.event, PolicyConfigured)), None)
    if goal is None or not isinstance(policy, PolicyConfigured):
        missing = "GoalAccepted" if goal is None else "PolicyConfigured"
        raise OrchestratorError(f"mission {mission_id!r}: the log holds no {missing}")
    assert isinstance(goal.event, GoalAccepted)
    log = MissionLog(
        mission_id,
        goal.event.robot,
        goal.position,
        policy,
        tuple(MissionOrder.from_payload(dict(o)) for o in goal.event.orders),
    )
    pending: list[RecordedEvent] = []
    for r in own:
        if r.event_type in DISPATCH_EVENT_TYPES:
            if r.stream_id == stream and not log.ticks and not pending and r.position > goal.position:
                log.robot = r.payload["robot"]  # the robot it had when it started
            continue
        if r.position <= goal.position or is_input(r.event_type) or r.correlation_id not in (None, mission_id):
            continue
        if r.correlation_id is None and r.stream_id != stream:
            continue
        if isinstance(r.event, TreeTicked):
            if r.event.inputs_through <= 0:
                raise NotFoldable(
                    f"mission {mission_id}: recorded at position {r.position} by a runner whose ticks did not "
                    "name the log position of their inputs (before the shared-world runtime); it cannot be re-derived"
                )
            log.ticks.append(RecordedTick(r, tuple(pending)))
            pending = []
        else:
            pending.append(r)
    log.trailing = pending
    return log


class RecordedThenLive:
    """The recorded planner outcomes while they last, then the live planner (a mission taken over)."""

    def __init__(self, recorded: RecordedPlanner, live: Planner | None) -> None:
        self.recorded = recorded
        self.live = live
        self.name = live.name if live is not None else recorded.name

    def plan(self, task: PlanningTask, time_limit: float = 60.0, memory_limit_mb: int = 2048) -> PlanOutcome:
        if self.recorded.remaining or self.live is None:
            return self.recorded.plan(task, time_limit, memory_limit_mb)
        return self.live.plan(task, time_limit, memory_limit_mb)


@dataclass
class FoldResult:
    """A mission re-derived from its log: the driver as it stood after its last recorded tick, and how it went."""

    driver: MissionDriver | None
    ticks: int
    matched: int
    divergence: Divergence | None
    finished: bool

    @property
    def identical(self) -> bool:
        return self.divergence is None


def fold_mission(
    records: Sequence[RecordedEvent],
    mission_id: str,
    *,
    rules: RecoveryRules | None = None,
    live_planner: Planner | None = None,
    log: MissionLog | None = None,
    world: WorldModel | None = None,
    tree_file: str | None = None,
) -> FoldResult:
    """Re-run `mission_id`'s recorded ticks against `records` (the log, decoded, in position order).

    `world`, when given, is the mission's world model folded to its first tick's
    `inputs_through` (callers that fold many missions keep one per robot); else it is
    folded here from `records`. Raises NotFoldable (see `mission_log`).
    """
    log = log or mission_log(records, mission_id)
    rules = rules or RecoveryRules.load()
    if not log.ticks:  # accepted and never ticked: nothing to re-derive
        return FoldResult(None, 0, 0, None, False)
    first = log.ticks[0]
    through = first.inputs_through
    own_robot = robot_stream(log.robot)
    if world is None:
        world = WorldModel()
        for r in records:
            if r.position > through:
                break
            if r.stream_id in (WORLD_STREAM, own_robot) and not (
                r.correlation_id == mission_id and not is_input(r.event_type)
            ):
                world.apply(r.event, r.position)
    planner = RecordedThenLive(RecordedPlanner(log.decisions), live_planner)
    driver = MissionDriver(
        mission_id=mission_id,
        robot=log.robot,
        orders=log.orders,
        policy=log.policy,
        world=world,
        position=through,
        started_at=first.ticked.sim_time or 0.0,
        planner=planner,
        rules=rules,
        tree_file=tree_file,
    )
    stream = mission_stream(mission_id)
    index = _first_after(records, through)
    # Records are in position order: the slice after the goal, not a scan of the log per mission.
    since_goal = records[_first_after(records, log.goal_position) : index]
    driver.fold_mission_inputs(r for r in since_goal if r.stream_id == stream)
    matched = 0
    for n, tick in enumerate(log.ticks):
        stop = _first_after(records, tick.inputs_through, index)
        driver.fold(records[index:stop])
        index = stop
        recorded = tick.ticked.event
        assert isinstance(recorded, TreeTicked)
        driver.set_counters(recorded.tick - 1, recorded.idle_ticks)
        try:
            out = driver.tick(tick.ticked.sim_time or 0.0)
        except (OrchestratorError, ValueError, KeyError) as exc:  # the code and the log disagree
            return FoldResult(
                driver, n, matched, _missing(log, tick, 0, f"the re-run failed: {type(exc).__name__}: {exc}"), False
            )
        divergence, count = _compare(log, tick, out)
        matched += count
        if divergence is not None:
            return FoldResult(driver, n + 1, matched, divergence, False)
    return FoldResult(driver, len(log.ticks), matched, None, log.finished)


def _first_after(records: Sequence[RecordedEvent], position: int, start: int = 0) -> int:
    lo, hi = start, len(records)
    while lo < hi:
        mid = (lo + hi) // 2
        if records[mid].position <= position:
            lo = mid + 1
        else:
            hi = mid
    return lo


def _compare(log: MissionLog, tick: RecordedTick, out: TickOutput) -> tuple[Divergence | None, int]:
    made = [(stream, event) for stream, events in out.batches(mission_stream(log.mission_id)) for event in events]
    expected = [*tick.decisions, tick.ticked]
    at = tick.ticked.sim_time
    for k, (stream_id, event) in enumerate(made):
        if k >= len(expected):
            return Divergence(
                log.mission_id, None, tick.ticked.position, stream_id, None, event.event_type, None,
                comparable(event_payload(event)), None, at, "the re-run decided more in this tick than the log records",
            ), k  # fmt: skip
        rec = expected[k]
        same_time = rec.sim_time is not None and at is not None and abs(rec.sim_time - at) <= _EPS
        # Equal events have equal payloads: only a difference is looked at as JSON (without wall-clock fields).
        if (
            rec.event_type != event.event_type
            or rec.stream_id != stream_id
            or (rec.event != event and comparable(rec.payload) != comparable(event_payload(event)))
        ):
            return Divergence(
                log.mission_id, rec.position, rec.position - 1, rec.stream_id, rec.event_type, event.event_type,
                comparable(rec.payload), comparable(event_payload(event)), rec.sim_time, at,
                "" if rec.stream_id == stream_id else f"the re-run appended to {stream_id}",
            ), k  # fmt: skip
        if not same_time:
            return Divergence(
                log.mission_id, rec.position, rec.position - 1, rec.stream_id, rec.event_type, event.event_type,
                comparable(rec.payload), comparable(event_payload(event)), rec.sim_time, at,
            ), k  # fmt: skip
    if len(made) < len(expected):
        return _missing(log, tick, len(made), "the re-run decided less in this tick than the log records"), len(made)
    return None, len(made)


def _missing(log: MissionLog, tick: RecordedTick, k: int, note: str) -> Divergence:
    rec = [*tick.decisions, tick.ticked][k]
    return Divergence(
        log.mission_id, rec.position, rec.position - 1, rec.stream_id, rec.event_type, None,
        comparable(rec.payload), None, rec.sim_time, None, note,
    )  # fmt: skip


def fold_all_worlds(records: Iterable[RecordedEvent], robots: Iterable[str]) -> dict[str, WorldModel]:
    """One world model per robot (the world stream and that robot's stream), folded over `records`."""
    models = {robot: WorldModel() for robot in robots}
    streams = {robot_stream(r): r for r in models}
    for r in records:
        if r.stream_id == WORLD_STREAM:
            for model in models.values():
                model.apply(r.event, r.position)
        elif r.stream_id in streams:
            models[streams[r.stream_id]].apply(r.event, r.position)
    return models


__all__ = [
    "FoldResult",
    "MissionLog",
    "NotFoldable",
    "RecordedThenLive",
    "RecordedTick",
    "fold_all_worlds",
    "fold_mission",
    "mission_log",
]
