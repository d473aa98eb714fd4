"""What-if replay: re-run a simulated mission under another retry/recovery policy and compare histories.

The case studies run in the deterministic simulator, so the faithful alternative
re-runs the mission from the start in a fresh simulation of the same scenario,
seed and starting world (its `SimulationStarted` event), with the same goal and the same outside
inputs at their recorded sim times (stock reports, new orders, operator answers),
and the other policy from the tick of POSITION on (a PolicyConfigured input; retry
counts take effect at their node's next fresh start, as BTCPP reads ports). It uses
the real planner; its events go to a MemoryLog, never into the recorded log.
"""

from __future__ import annotations

import dataclasses
import tomllib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

from orchestrator.errors import ConfigurationError
from orchestrator.events import PolicyConfigured, end_event_types
from orchestrator.knowledge.rules import RecoveryRules
from orchestrator.mission.runner import MissionRunner, Responder, ScheduledInput
from orchestrator.mission.simulation import start_simulation
from orchestrator.planning import Planner
from orchestrator.replay.history import MissionHistory, fold_world, mission_history
from orchestrator.replay.memlog import MemoryLog
from orchestrator.replay.verify import comparable, world_start
from orchestrator.store import EventStore, RecordedEvent

_EPS = 1e-9
#: Outside inputs a what-if feeds again; the simulator re-creates its own observations.
_OUTSIDE = ("OrderAdded", "OperatorResponded")
_NOT_COMPARED = frozenset({"PolicyConfigured", "SimulationStarted"})


@dataclass(frozen=True)
class WhatIfReport:
    """Where the recorded and the alternative histories part, and how each ends."""

    mission_id: str
    policy: PolicyConfigured
    from_position: int
    parted_at: int | None  # recorded position of the first differing event (None: no difference)
    recorded_event: str | None
    alternative_event: str | None
    alternative_sim_time: float | None
    recorded_outcome: str
    recorded_sim_time: float
    outcome: str
    delivered: tuple[str, ...]
    sim_time: float
    events: int

    def describe(self) -> str:
        if self.parted_at is None and self.recorded_event is None and self.alternative_event is None:
            parting = "the histories do not part"
        elif self.parted_at is None:
            parting = (
                f"the histories part after the recorded end: the alternative goes on with {self.alternative_event}"
            )
        else:
            alt = self.alternative_event or "nothing (it ended)"
            at = "" if self.alternative_sim_time is None else f" at sim time {self.alternative_sim_time:.1f} s"
            parting = (
                f"the histories part at position {self.parted_at}: recorded {self.recorded_event}, "
                f"alternative {alt}{at}"
            )
        return (
            f"mission {self.mission_id}, policy from position {self.from_position}: {self.policy}\n"
            f"{parting}\n"
            f"recorded:    {self.recorded_outcome} at sim time {self.recorded_sim_time:.1f} s\n"
            f"alternative: {self.outcome} at sim time {self.sim_time:.1f} s, delivered "
            f"{', '.join(self.delivered) or 'nothing'} ({self.events} events)"
        )


def load_policy_file(path: str | Path, base: PolicyConfigured) -> PolicyConfigured:
    """`base` with the fields a TOML file sets; ConfigurationError names the file and the field."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ConfigurationError(f"{path}: cannot read the policy file: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigurationError(f"{path}: not valid TOML: {exc}") from None
    fields = {f.name: f for f in dataclasses.fields(PolicyConfigured)}
    defaults = PolicyConfigured()
    changes = {}
    for key, value in data.items():
        if key not in fields:
            raise ConfigurationError(f"{path}: unknown field {key!r} (known: {', '.join(fields)})")
        kind = type(getattr(defaults, key))
        ok = (isinstance(value, kind) and not isinstance(value, bool)) or (
            kind is float and isinstance(value, int) and not isinstance(value, bool)
        )
        if not ok:
            raise ConfigurationError(f"{path}: field {key!r} must be {kind.__name__}, got {value!r}")
        if kind is int and value < 0:
            raise ConfigurationError(f"{path}: field {key!r} must be >= 0, got {value}")
        if key in ("tick_period", "repeat_delay") and not value > 0:
            raise ConfigurationError(f"{path}: field {key!r} must be > 0, got {value}")
        changes[key] = float(value) if kind is float else value
    changes.setdefault("name", f"what-if:{path.stem}")
    return dataclasses.replace(base, **changes)


def outside_inputs(history: MissionHistory) -> list[ScheduledInput]:
    """The recorded inputs that came from outside the simulator (not its pose/inventory reports)."""
    out = []
    for item in history.inputs:
        event = item.scheduled.event
        if event.event_type in _OUTSIDE or (event.event_type == "ObservationRecorded" and event.source != "sim"):
            out.append(item.scheduled)
    return out


def what_if(
    store: EventStore,
    mission_id: str,
    policy: PolicyConfigured,
    from_position: int | None = None,
    *,
    inputs: Iterable[ScheduledInput] | None = None,
    responders: Iterable[Responder] = (),
    rules: RecoveryRules | None = None,
    planner: Planner | None = None,
    records: Sequence[RecordedEvent] | None = None,
) -> WhatIfReport:
    """Re-run `mission_id` under `policy` from `from_position` (default: its start); see module docstring.

    `inputs` replaces the recorded outside inputs (and `responders` adds scripted ones).
    Raises ConfigurationError for an unknown mission, a mission not run in the simulator,
    or a position outside the mission.
    """
    records = list(store.read_all()) if records is None else records
    history = mission_history(records, mission_id)
    if history.simulation is None:
        raise ConfigurationError(
            f"mission {mission_id!r} has no SimulationStarted event: a what-if needs its scenario and seed"
        )
    own = [r for r in records if r.position in history.covered and r.correlation_id == mission_id]
    start = history.first_position
    position = start if from_position is None else from_position
    at = next((r.sim_time or 0.0 for r in own if r.position == position), None)
    if at is None:
        raise ConfigurationError(
            f"position {position} is not an event of mission {mission_id!r} (its events: {start}..{history.last_position})"
        )
    policy_position = next(r.position for r in own if r.event_type == "PolicyConfigured")
    world = fold_world(None, (r for r in records if r.position < world_start(history)))
    scheduled = list(outside_inputs(history) if inputs is None else inputs)
    initial = policy
    if position > policy_position:
        initial = history.policy
        scheduled.append(ScheduledInput(at, f"mission-{mission_id}", policy))
        scheduled.sort(key=lambda i: i.at)
    sim = history.simulation
    log = MemoryLog()
    result = MissionRunner(
        log,
        start_simulation(sim, world, history.robot),
        mission_id=mission_id,
        robot=history.robot,
        orders=history.orders,
        policy=initial,
        planner=planner,
        rules=rules,
        inputs=scheduled,
        responders=responders,
        max_sim_time=sim.max_sim_time,
        world=world,
        halts=history.halts,
    ).run()
    parted = _parting(own, log.records)
    recorded_end = next((r for r in reversed(own) if r.event_type in end_event_types()), None)
    recorded_outcome = {"MissionCompleted": "completed", "MissionAborted": "aborted"}.get(
        recorded_end.event_type if recorded_end else "", "unfinished"
    )
    return WhatIfReport(
        mission_id,
        policy,
        position,
        *parted,
        recorded_outcome,
        max((r.sim_time or 0.0) for r in own),
        result.outcome,
        result.delivered,
        result.sim_time,
        len(log.records),
    )


def _parting(recorded: list[RecordedEvent], alternative: list[RecordedEvent]):
    """(recorded position, recorded type, alternative type, alternative sim time) of the first difference."""
    rec = [r for r in recorded if r.event_type not in _NOT_COMPARED]
    alt = [r for r in alternative if r.event_type not in _NOT_COMPARED]
    for i in range(max(len(rec), len(alt))):
        r = rec[i] if i < len(rec) else None
        a = alt[i] if i < len(alt) else None
        if r is not None and a is not None and _same(r, a):
            continue
        return (
            r.position if r else None,
            r.event_type if r else None,
            a.event_type if a else None,
            a.sim_time if a else None,
        )
    return (None, None, None, None)


def _same(r: RecordedEvent, a: RecordedEvent) -> bool:
    return (
        r.stream_id == a.stream_id
        and r.event_type == a.event_type
        and abs((r.sim_time or 0.0) - (a.sim_time or 0.0)) <= _EPS
        and comparable(r.payload) == comparable(a.payload)
    )


__all__ = ["WhatIfReport", "load_policy_file", "outside_inputs", "what_if"]
