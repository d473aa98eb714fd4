"""Deterministic replay: re-derive every decision of a mission from its recorded inputs and compare.

The mission's tree runs again under the current code with a RecordedAdapter and a
RecordedPlanner (`recorded.py`), its recorded inputs fed at their recorded sim
times, into a MemoryLog; each decision is compared with the recorded one as it is
appended (event type, stream, sim time, payload without wall-clock fields), and
the first mismatch stops the replay. It never writes to the log it verifies.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from orchestrator.errors import OrchestratorError
from orchestrator.events import Event, end_event_types, event_payload
from orchestrator.knowledge.rules import RecoveryRules
from orchestrator.knowledge.world import WorldModel
from orchestrator.mission.runner import MissionRunner
from orchestrator.replay.history import (
    INPUT_TYPES,
    WALL_CLOCK_FIELDS,
    MissionHistory,
    fold_world,
    history_of,
    index_missions,
    mission_history,
    mission_ids,
    outside_answers,
)
from orchestrator.replay.memlog import MemoryLog
from orchestrator.replay.recorded import RecordedAdapter, RecordedPlanner
from orchestrator.replay.settled import SettledTickRecorder
from orchestrator.store import EventStore, RecordedEvent

_EPS = 1e-9
_ENDS = end_event_types()
_SHOWN = 300  # characters of a payload value shown in a diff


def plain(value):
    """`value` as JSON would give it back: tuples become lists, all the way down."""
    if isinstance(value, (tuple, list)):
        return [plain(v) for v in value]
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    return value


def comparable(payload: dict) -> dict:
    """A payload without its wall-clock fields, as JSON values."""
    return {k: plain(v) for k, v in payload.items() if k not in WALL_CLOCK_FIELDS}


@dataclass(frozen=True)
class Divergence:
    """The first decision the replay made differently from the log.

    `position` is the recorded event's (None when the replay decided more than the
    log records, after `after_position`); `actual_*` are None when it decided less.
    """

    mission_id: str
    position: int | None
    after_position: int
    stream_id: str
    expected_type: str | None
    actual_type: str | None
    expected: dict | None
    actual: dict | None
    expected_sim_time: float | None = None
    actual_sim_time: float | None = None
    note: str = ""

    def differences(self) -> list[str]:
        """One line per differing field (or the whole payloads when the event types differ)."""
        if self.expected is None or self.actual is None or self.expected_type != self.actual_type:
            return [f"  expected: {_short(self.expected)}", f"  actual:   {_short(self.actual)}"]
        lines = []
        if self.expected_sim_time != self.actual_sim_time:
            lines.append(f"  sim_time: expected {self.expected_sim_time!r}, actual {self.actual_sim_time!r}")
        for key in sorted(set(self.expected) | set(self.actual)):
            exp, act = self.expected.get(key, "<absent>"), self.actual.get(key, "<absent>")
            if exp != act:
                lines.append(f"  {key}: expected {_short(exp)}, actual {_short(act)}")
        return lines

    def describe(self) -> str:
        where = (
            f"position {self.position}"
            if self.position is not None
            else f"after position {self.after_position} (end of the recorded mission)"
        )
        head = (
            f"mission {self.mission_id}: first divergence at {where} ({self.stream_id}): "
            f"expected {self.expected_type or 'nothing'}, replay gave {self.actual_type or 'nothing'}"
        )
        return "\n".join([head, *([f"  {self.note}"] if self.note else []), *self.differences()])


def _short(value) -> str:
    text = repr(value)
    return text if len(text) <= _SHOWN else text[: _SHOWN - 3] + "..."


@dataclass(frozen=True)
class ReplayReport:
    """How one mission's replay went: decisions compared, and the first divergence if any."""

    mission_id: str
    events: int
    decisions: int
    divergence: Divergence | None
    #: False for a mission the log shows still running: the replay stops where the log ends.
    finished: bool = True
    #: Ticks counted without running them: they repeated a settled tick (settled.py).
    skipped_ticks: int = 0

    @property
    def identical(self) -> bool:
        return self.divergence is None


class _Diverged(Exception):
    """Stops a replay at its first divergence (internal; reported as a Divergence)."""

    def __init__(self, divergence: Divergence) -> None:
        super().__init__(divergence.describe())
        self.divergence = divergence


class _LogEnded(Exception):
    """Stops the replay of an unfinished mission once it has made every recorded decision."""


class DecisionChecker:
    """Compares the decisions appended to a MemoryLog, in order, with the recorded ones."""

    def __init__(self, history: MissionHistory) -> None:
        self.history = history
        self.expected: Sequence[RecordedEvent] = history.decisions
        self.finished = any(r.event_type in _ENDS for r in history.decisions)
        self.matched = 0

    def __call__(self, stream_id: str, items: list[tuple[Event, float | None]]) -> None:
        for event, at in items:
            if event.event_type in INPUT_TYPES:
                continue
            actual = comparable(event_payload(event))
            if self.matched >= len(self.expected):
                if not self.finished:
                    raise _LogEnded()
                raise _Diverged(
                    Divergence(
                        self.history.mission_id,
                        None,
                        self.history.last_position,
                        stream_id,
                        None,
                        event.event_type,
                        None,
                        actual,
                        None,
                        at,
                    )
                )
            rec = self.expected[self.matched]
            expected = comparable(rec.payload)
            same_time = at is not None and rec.sim_time is not None and abs(at - rec.sim_time) <= _EPS
            if (
                rec.event_type != event.event_type
                or rec.stream_id != stream_id
                or expected != actual
                or not (same_time or at == rec.sim_time)
            ):
                raise _Diverged(
                    Divergence(
                        self.history.mission_id,
                        rec.position,
                        rec.position - 1,
                        rec.stream_id,
                        rec.event_type,
                        event.event_type,
                        expected,
                        actual,
                        rec.sim_time,
                        at,
                        "" if rec.stream_id == stream_id else f"replay appended to {stream_id}",
                    )
                )
            self.matched += 1

    def missing(self, note: str = "") -> Divergence | None:
        """The first recorded decision the replay never made (None: all were made)."""
        if self.matched >= len(self.expected):
            return None
        rec = self.expected[self.matched]
        return Divergence(
            self.history.mission_id,
            rec.position,
            rec.position - 1,
            rec.stream_id,
            rec.event_type,
            None,
            comparable(rec.payload),
            None,
            rec.sim_time,
            None,
            note or "the replay ended without making this decision",
        )


def replay_history(
    history: MissionHistory, world: WorldModel, rules: RecoveryRules, *, skip_settled: bool = True
) -> ReplayReport:
    """Re-run one mission from its history against `world` (folded up to its start; it is changed).

    With `skip_settled` the ticks that provably repeat a settled tick are counted, not run (settled.py).
    """
    checker = DecisionChecker(history)
    robot_stream = f"robot-{history.robot}"
    poses = [(i.scheduled.at, i.scheduled.event) for i in history.inputs if i.scheduled.stream_id == robot_stream]
    adapter = RecordedAdapter(history.robot, history.decisions, poses)
    limit = history.simulation.max_sim_time if history.simulation else 1800.0
    if not checker.finished:  # still running when the log was read: replay up to its last tick
        last = max((r.sim_time or 0.0 for r in history.decisions), default=0.0)
        limit = min(limit, last + history.policy.tick_period)
    recorder: SettledTickRecorder | None = None

    def observe(stream_id: str, items: list[tuple[Event, float | None]]) -> None:
        if recorder is not None:
            for event, _ in items:
                if event.event_type in INPUT_TYPES:
                    recorder.input_arrived(event)
        checker(stream_id, items)

    runner = MissionRunner(
        MemoryLog(observe),
        adapter,
        mission_id=history.mission_id,
        robot=history.robot,
        orders=history.orders,
        policy=history.policy,
        planner=RecordedPlanner(history.decisions),
        rules=rules,
        inputs=[i.scheduled for i in history.inputs],
        max_sim_time=limit,
        world=world,
        halts=history.halts,
    )
    if skip_settled:
        recorder = runner.recorder = SettledTickRecorder(history.mission_id, runner.tree, runner.ctx, adapter)
    divergence: Divergence | None
    events = len(history.covered)
    try:
        runner.run()
        divergence = checker.missing()
    except _Diverged as stop:
        divergence = stop.divergence
    except _LogEnded:
        divergence = None
    except (OrchestratorError, ValueError, KeyError) as exc:  # the replayed tree failed: the log and code disagree
        divergence = checker.missing(f"the replay failed: {type(exc).__name__}: {exc}")
    skipped = recorder.skipped if recorder is not None else 0
    return ReplayReport(history.mission_id, events, checker.matched, divergence, checker.finished, skipped)


def verify(
    store: EventStore,
    mission_id: str | None = None,
    *,
    rules: RecoveryRules | None = None,
    records: Sequence[RecordedEvent] | None = None,
    skip_settled: bool = True,
) -> list[ReplayReport]:
    """Replay one mission (or every mission, in order of their start) and compare; stops at a divergence.

    `skip_settled=False` runs every tick (the same reports, slower; see settled.py).
    Raises ConfigurationError for a mission the log does not hold.
    """
    records = list(store.read_all()) if records is None else records
    rules = rules or RecoveryRules.load()
    if mission_id is not None:
        history = mission_history(records, mission_id)
        start = world_start(history)
        world = fold_world(None, (r for r in records if r.position < start))
        return [replay_history(history, world, rules, skip_settled=skip_settled)]
    reports: list[ReplayReport] = []
    world: WorldModel | None = None
    done: set[int] = set()  # positions re-created by the replays so far
    done_last = 0  # the greatest of them
    index = 0
    own = index_missions(records)
    answers = outside_answers(records)
    for mid in mission_ids(records):
        history = history_of(mid, own[mid], answers)
        start = world_start(history)
        if done and done_last >= start:
            # Missions overlapped: an earlier replay folded what this mission could not have seen yet.
            world, done, done_last, index = None, set(), 0, 0
        prefix = []
        while index < len(records) and records[index].position < start:
            prefix.append(records[index])
            index += 1
        # The world as the log says at the mission's start; earlier missions' replays folded their own part.
        world = fold_world(world, prefix, done)
        report = replay_history(history, world, rules, skip_settled=skip_settled)
        reports.append(report)
        done |= history.covered
        done_last = max(done_last, max(history.covered, default=0))
        if not report.identical:
            break
    return reports


def world_start(history: MissionHistory) -> int:
    """The first position a mission's world does not hold: after its SimulationStarted's world
    position (a daemon's mission), else its first event (the world it was run against)."""
    simulation = history.simulation
    if simulation is not None and simulation.world_position is not None:
        return simulation.world_position + 1
    return history.first_position


__all__ = ["DecisionChecker", "Divergence", "ReplayReport", "comparable", "plain", "replay_history", "verify"]
