"""Deterministic replay: re-derive every decision of a mission from its recorded inputs and compare.

Built on the runtime's fold (`orchestrator.runtime.fold`): each mission's recorded
ticks are run again at their sim times, after taking in the log up to the position
each tick had read, and what they decide is compared with what the log recorded
(event type, stream, sim time, payload without wall-clock fields); the first
mismatch is reported with its position and both payloads. Ticks the log only
counts are not run (they changed nothing). It never writes to the log it verifies.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from orchestrator.errors import ConfigurationError, OrchestratorError
from orchestrator.events import GoalAccepted
from orchestrator.knowledge.rules import RecoveryRules
from orchestrator.knowledge.world import WorldModel
from orchestrator.runtime.divergence import Divergence, comparable, plain
from orchestrator.runtime.fold import MissionLog, NotFoldable, fold_mission, mission_log
from orchestrator.store import EventStore, RecordedEvent
from orchestrator.vocabulary import WORLD_STREAM, is_input, mission_of_stream, robot_stream


@dataclass(frozen=True)
class ReplayReport:
    """How one mission's replay went: decisions compared, and the first divergence if any."""

    mission_id: str
    events: int
    decisions: int
    divergence: Divergence | None
    #: False for a mission the log shows still running: the replay stops where the log ends.
    finished: bool = True
    #: Ticks the log counts without recording them: they changed nothing and are not run.
    skipped_ticks: int = 0
    #: Why the mission cannot be re-derived at all (a log of an older runtime), else "".
    unfoldable: str = ""

    @property
    def identical(self) -> bool:
        return self.divergence is None and not self.unfoldable

    def describe(self) -> str:
        if self.unfoldable:
            return f"mission {self.mission_id}: {self.unfoldable}"
        if self.divergence is not None:
            return self.divergence.describe()
        return f"{self.mission_id}: identical ({self.decisions} decisions of {self.events} events)"


def mission_ids(records: Sequence[RecordedEvent]) -> list[str]:
    """Missions in order of their goal (streams `mission-<id>` with a GoalAccepted)."""
    return [mid for r in records if isinstance(r.event, GoalAccepted) and (mid := mission_of_stream(r.stream_id))]


class _RobotWorlds:
    """One world model per robot, folded forward over the log as missions are replayed in order."""

    def __init__(self, records: Sequence[RecordedEvent]) -> None:
        self.records = records
        self._models: dict[str, tuple[WorldModel, int, int]] = {}  # robot -> (model, index, position)

    def at(self, robot: str, position: int) -> WorldModel:
        """A copy of `robot`'s world model folded through `position` (the world stream and the robot's)."""
        kept = self._models.get(robot)
        if kept is None or kept[2] > position:
            kept = (WorldModel(), 0, 0)
        model, index, _ = kept
        own = robot_stream(robot)
        records = self.records
        while index < len(records) and records[index].position <= position:
            r = records[index]
            index += 1
            if r.stream_id in (WORLD_STREAM, own):
                model.apply(r.event, r.position)
        self._models[robot] = (model, index, position)
        return model.copy()


def verify(
    store: EventStore,
    mission_id: str | None = None,
    *,
    rules: RecoveryRules | None = None,
    records: Sequence[RecordedEvent] | None = None,
    missions: Sequence[str] | None = None,
) -> list[ReplayReport]:
    """Replay one mission (or `missions`, or every mission, in order of their goals) and compare; stops at
    a divergence. Each mission replays on its own (its robot's world as the log has it), so any subset
    gives the same reports for its missions.

    Raises ConfigurationError for a mission the log does not hold.
    """
    records = list(store.read_all()) if records is None else records
    rules = rules or RecoveryRules.load()
    if mission_id is not None:
        ids = [mission_id]
    else:
        ids = mission_ids(records) if missions is None else list(missions)
    worlds = _RobotWorlds(records)
    logs = _mission_logs(records, ids)
    reports: list[ReplayReport] = []
    for mid in ids:
        report = _verify_one(records, mid, logs.get(mid), rules, worlds)
        reports.append(report)
        if not report.identical:
            break
    return reports


def _verify_one(
    records: Sequence[RecordedEvent], mid: str, log: MissionLog | str | None, rules: RecoveryRules, worlds: _RobotWorlds
) -> ReplayReport:
    if log is None:
        raise ConfigurationError(f"no mission {mid!r} in the log")
    if isinstance(log, str):
        return ReplayReport(mid, 0, 0, None, False, 0, log)
    events = len(log.decisions) + 2
    if not log.ticks:
        return ReplayReport(mid, events, 0, None, False)
    world = worlds.at(log.robot, log.ticks[0].inputs_through)
    try:
        result = fold_mission(records, mid, rules=rules, log=log, world=world)
    except OrchestratorError as exc:
        return ReplayReport(mid, events, 0, None, False, 0, f"the replay failed: {exc}")
    skipped = sum(t.ticked.event.idle_ticks for t in log.ticks)  # type: ignore[union-attr]
    return ReplayReport(mid, events, result.matched, result.divergence, result.finished, skipped)


def _mission_logs(records: Sequence[RecordedEvent], ids: Sequence[str]) -> dict[str, MissionLog | str]:
    """Each mission's log, splitting the records once (a mission that cannot be folded: why, as text)."""
    wanted = set(ids)
    own: dict[str, list[RecordedEvent]] = {}
    for r in records:
        mid = mission_of_stream(r.stream_id)
        if mid is None and r.correlation_id is not None and not is_input(r.event_type):
            mid = r.correlation_id
        if mid in wanted:
            own.setdefault(mid, []).append(r)
    out: dict[str, MissionLog | str] = {}
    for mid, mine in own.items():
        try:
            out[mid] = mission_log(mine, mid)
        except NotFoldable as exc:
            out[mid] = str(exc).removeprefix(f"mission {mid}: ")
        except OrchestratorError:
            continue
    return out


__all__ = ["Divergence", "ReplayReport", "comparable", "mission_ids", "plain", "verify"]
