"""What-if replay: re-run a mission under another retry/recovery policy and compare histories.

The alternative re-runs the world from the `WorldStarted` the mission ran under (the
same scenario and seed) in lockstep, with the mission's goal, the same outside inputs
at their recorded sim times (stock reports, new orders, operator answers: whatever
entered the log from neither the simulator nor the mission), and the other policy
from the tick of POSITION on (a PolicyConfigured input; retry counts take effect at
their node's next fresh start, as BTCPP reads ports). It uses the real planner; its
events go to a MemoryLog, never into the recorded log. The world's own reports are
re-created by the simulator, so where the policy changes what the robot does, the
world answers differently.
"""

from __future__ import annotations

import dataclasses
import tomllib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

from orchestrator.errors import ConfigurationError
from orchestrator.events import (
    GoalAccepted,
    OperatorResponded,
    OrderAdded,
    OrderWithdrawn,
    PolicyConfigured,
    WorldStarted,
)
from orchestrator.knowledge.rules import RecoveryRules
from orchestrator.planning import Planner
from orchestrator.replay.memlog import MemoryLog
from orchestrator.runtime.divergence import comparable
from orchestrator.runtime.fold import mission_log
from orchestrator.runtime.lockstep import Lockstep
from orchestrator.runtime.scripts import Responder, ScheduledInput, Script
from orchestrator.runtime.world_host import WorldHost
from orchestrator.store import EventStore, RecordedEvent
from orchestrator.vocabulary import END_EVENT_TYPES, WORLD_STREAM, mission_stream

_EPS = 1e-9
_NOT_COMPARED = frozenset({"PolicyConfigured", "WorldStarted"})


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
        if kind is tuple:  # a list of names, e.g. high_priority_classes
            if not (isinstance(value, list) and all(isinstance(v, str) for v in value)):
                raise ConfigurationError(f"{path}: field {key!r} must be a list of strings, got {value!r}")
            changes[key] = tuple(value)
            continue
        ok = (isinstance(value, kind) and not isinstance(value, bool)) or (
            kind is float and isinstance(value, int) and not isinstance(value, bool)
        )
        if not ok:
            raise ConfigurationError(f"{path}: field {key!r} must be {kind.__name__}, got {value!r}")
        if kind is int and value < 0:
            raise ConfigurationError(f"{path}: field {key!r} must be >= 0, got {value}")
        if key in ("tick_period", "repeat_delay", "max_sim_time") and not value > 0:
            raise ConfigurationError(f"{path}: field {key!r} must be > 0, got {value}")
        changes[key] = float(value) if kind is float else value
    changes.setdefault("name", f"what-if:{path.stem}")
    return dataclasses.replace(base, **changes)


def outside_inputs(records: Sequence[RecordedEvent], mission_id: str, after: int) -> list[ScheduledInput]:
    """The inputs after position `after` that came from neither the simulator nor a mission: new
    orders and answers for `mission_id`, and observations of the world's own sensors."""
    stream = mission_stream(mission_id)
    out = []
    for r in records:
        if r.position <= after or r.event is None:
            continue
        event = r.event
        ours = r.stream_id == stream and isinstance(event, (OrderAdded, OrderWithdrawn, OperatorResponded))
        sensor = r.stream_id == WORLD_STREAM and r.correlation_id is None and event.event_type == "ObservationRecorded"
        sensor = sensor and getattr(event, "source", "sim") != "sim"
        legacy_answer = r.stream_id == WORLD_STREAM and isinstance(event, OperatorResponded)
        if ours or sensor or legacy_answer:
            out.append(ScheduledInput(r.sim_time or 0.0, r.stream_id, event))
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
    Raises ConfigurationError for an unknown mission, a mission with no simulated world,
    or a position outside the mission.
    """
    from sim.scenario import load_scenario

    records = list(store.read_all()) if records is None else records
    log = mission_log(records, mission_id)
    stream = mission_stream(mission_id)
    own = [r for r in records if r.stream_id == stream or (r.correlation_id == mission_id)]
    goal = next(r for r in own if isinstance(r.event, GoalAccepted))
    started = next(
        (r for r in reversed(records) if r.position < goal.position and isinstance(r.event, WorldStarted)), None
    )
    if started is None or not isinstance(started.event, WorldStarted):
        raise ConfigurationError(
            f"mission {mission_id!r} ran in no simulated world (no WorldStarted before its goal): "
            "a what-if needs the scenario and seed"
        )
    position = goal.position if from_position is None else from_position
    at = next((r.sim_time or 0.0 for r in own if r.position == position), None)
    if at is None:
        raise ConfigurationError(
            f"position {position} is not an event of mission {mission_id!r} "
            f"(its events: {own[0].position}..{own[-1].position})"
        )
    scheduled = list(outside_inputs(records, mission_id, goal.position) if inputs is None else inputs)
    initial = policy
    if position > goal.position:
        initial = log.policy
        scheduled.append(ScheduledInput(at, stream, policy))
    memory = MemoryLog()
    for r in records:  # the world as it stood when the simulation started
        if r.position < started.position and r.stream_id == WORLD_STREAM and r.event is not None:
            memory.append(WORLD_STREAM, [r.event], -1, sim_time=r.sim_time)
    world_started: WorldStarted = started.event
    world = WorldHost.start(
        memory, load_scenario(world_started.scenario), world_started.seed, pace=0.0, source=world_started.scenario
    )
    loop = Lockstep(
        memory,
        world,
        tick_period=initial.tick_period,
        script=Script(scheduled, responders),
        planner=planner,
        rules=rules,
    )
    loop.run(until=lambda: loop.now + 1e-9 >= (goal.sim_time or 0.0))
    loop.start_mission(mission_id, log.robot, log.orders, initial)
    loop.run()
    end = loop.ended[mission_id]
    alternative = [r for r in memory.records if r.stream_id == stream or r.correlation_id == mission_id]
    parted = _parting(own, alternative)
    recorded_end = next((r for r in reversed(own) if r.event_type in END_EVENT_TYPES), None)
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
        end.outcome,
        end.delivered,
        end.sim_time,
        len(memory.records),
    )


def _parting(recorded: list[RecordedEvent], alternative: list[RecordedEvent]):
    """(recorded position, recorded type, alternative type, alternative sim time) of the first difference
    between the mission's own events (inputs it was fed aside)."""
    rec = [r for r in recorded if r.event_type not in _NOT_COMPARED and not _fed(r)]
    alt = [r for r in alternative if r.event_type not in _NOT_COMPARED and not _fed(r)]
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


def _fed(r: RecordedEvent) -> bool:
    return r.event_type in ("OrderAdded", "OrderWithdrawn", "OperatorResponded", "ActionAccepted", "ActionEnded")


def _same(r: RecordedEvent, a: RecordedEvent) -> bool:
    return (
        r.stream_id == a.stream_id
        and r.event_type == a.event_type
        and abs((r.sim_time or 0.0) - (a.sim_time or 0.0)) <= _EPS
        and comparable(r.payload) == comparable(a.payload)
    )


__all__ = ["WhatIfReport", "load_policy_file", "outside_inputs", "what_if"]
