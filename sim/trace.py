"""The simulation trace: JSON lines of {t, kind, ...}, and their translation into log events.

Kinds: `meta` (scenario, seed, map, locations), `pose` (robot pose, battery,
localisation, docked, at the scenario's pose period), `path` (a planned global
path), `action_started`, `action_finished`, `inventory` (a component moved),
`fault` (an injected fault), `step_aside` / `stepped_aside` (a robot with no running
action drives off another's route, and where it stopped: `sim.stepaside`), `spot_held` (a
move waits for another robot to leave its destination). Lines are written with sorted keys and rounded
floats so a trace is byte-identical for the same seed and scenario. This module
does not run anything; `sim.fleet` produces records, `to_events` maps them.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from orchestrator.errors import ConfigurationError
from orchestrator.events import (
    ActionFinished,
    ActionStarted,
    Event,
    InventoryChanged,
    ObservationRecorded,
)

KINDS = (
    "meta",
    "pose",
    "path",
    "action_started",
    "action_finished",
    "inventory",
    "fault",
    "step_aside",
    "stepped_aside",
    "spot_held",
)
_DIGITS = 4


class TraceError(ConfigurationError):
    """A trace file is unreadable or malformed; the message names file and line."""


@dataclass(frozen=True, slots=True)
class TraceRecord:
    t: float
    kind: str
    data: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> str:
        body = {"t": round(self.t, _DIGITS), "kind": self.kind, **_rounded(self.data)}
        return json.dumps(body, sort_keys=True, separators=(",", ":"), allow_nan=False)


def _rounded(value: Any) -> Any:
    if isinstance(value, float):
        rounded = round(value, _DIGITS)
        return 0.0 if rounded == 0 else rounded  # no "-0.0": identical runs must print identically
    if isinstance(value, dict):
        return {k: _rounded(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_rounded(v) for v in value]
    return value


class TraceWriter:
    """Collects records in order and optionally streams them to a text file."""

    def __init__(self, out: TextIO | None = None) -> None:
        self.records: list[TraceRecord] = []
        self._out = out

    def emit(self, t: float, kind: str, **data: Any) -> TraceRecord:
        if kind not in KINDS:
            raise ValueError(f"unknown trace record kind {kind!r}")
        record = TraceRecord(float(t), kind, data)
        self.records.append(record)
        if self._out is not None:
            self._out.write(record.to_json() + "\n")
        return record

    def dumps(self) -> str:
        return "".join(r.to_json() + "\n" for r in self.records)


def read_trace(path: Path) -> list[TraceRecord]:
    """Parse a trace file; TraceError names file and line of a bad record."""
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise TraceError(f"{path}: cannot read trace: {exc.strerror or exc}") from None
    return list(parse_trace(lines, str(path)))


def parse_trace(lines: Iterable[str], name: str = "<trace>") -> Iterator[TraceRecord]:
    for number, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            body = json.loads(line)
        except json.JSONDecodeError as exc:
            raise TraceError(f"{name}:{number}: not JSON ({exc.msg})") from None
        if not isinstance(body, dict) or "t" not in body or "kind" not in body:
            raise TraceError(f"{name}:{number}: a trace record is an object with 't' and 'kind'")
        if body["kind"] not in KINDS:
            raise TraceError(f"{name}:{number}: unknown record kind {body['kind']!r}")
        t = body.pop("t")
        kind = body.pop("kind")
        if isinstance(t, bool) or not isinstance(t, (int, float)):
            raise TraceError(f"{name}:{number}: field 't' must be a number, got {t!r}")
        yield TraceRecord(float(t), kind, body)


@dataclass(frozen=True, slots=True)
class TraceEvent:
    """An event ready to append: its stream, the sim time for the envelope, the event."""

    stream_id: str
    sim_time: float
    event: Event


def to_events(records: Iterable[TraceRecord], mission_id: str = "sim") -> list[TraceEvent]:
    """Log events for a trace: actions on the mission stream, poses on robot streams, the rest on `world`.

    `meta` and `path` records become ObservationRecorded on `world` and the robot's stream.
    """
    out: list[TraceEvent] = []
    mission_stream = f"mission-{mission_id}"
    for r in records:
        d = r.data
        if r.kind == "action_started":
            out.append(
                TraceEvent(
                    mission_stream,
                    r.t,
                    ActionStarted(mission_id=mission_id, robot=d["robot"], action=d["action"], args=tuple(d["args"])),
                )
            )
        elif r.kind == "action_finished":
            out.append(
                TraceEvent(
                    mission_stream,
                    r.t,
                    ActionFinished(
                        mission_id=mission_id,
                        robot=d["robot"],
                        action=d["action"],
                        args=tuple(d["args"]),
                        status=d["status"],
                        failure_kind=d.get("failure_kind"),
                        detail=d.get("detail", ""),
                    ),
                )
            )
        elif r.kind == "inventory":
            out.append(
                TraceEvent(
                    "world",
                    r.t,
                    InventoryChanged(
                        component=d["component"],
                        component_type=d["type"],
                        location=d.get("location"),
                        previous_location=d.get("previous"),
                    ),
                )
            )
        elif r.kind in ("pose", "path"):
            robot = d["robot"]
            data = {k: v for k, v in _rounded(d).items() if k != "robot"}
            out.append(TraceEvent(f"robot-{robot}", r.t, ObservationRecorded(source=robot, kind=r.kind, data=data)))
        else:  # meta, fault
            out.append(TraceEvent("world", r.t, ObservationRecorded(source="sim", kind=r.kind, data=_rounded(d))))
    return out


def append_trace(store, events: Iterable[TraceEvent], correlation_id: str | None = None) -> int:
    """Append trace events to an event store in trace order, one append per run of one stream.

    Each event keeps its own sim time; returns how many were appended. `store` is an
    `orchestrator.store.EventStore` (a ConcurrencyError means someone else wrote meanwhile).
    """
    from orchestrator.store.base import NewEvent

    batches: list[tuple[str, list[NewEvent]]] = []
    for e in events:
        if not batches or batches[-1][0] != e.stream_id:
            batches.append((e.stream_id, []))
        batches[-1][1].append(NewEvent(e.event, sim_time=e.sim_time))
    count = 0
    for stream_id, batch in batches:
        store.append(stream_id, batch, store.stream_version(stream_id), correlation_id=correlation_id)
        count += len(batch)
    return count
