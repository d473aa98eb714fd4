"""World snapshots in the log: how a `WorldSnapshot`'s state is packed, and where a new owner starts from.

A snapshot's state is the simulator's (`sim.fleet.Fleet.snapshot`) and the world host's
own bookkeeping (which fleet job answers which mission's action). It is stored
compressed (zlib, then base64 so that it stays JSON text): a busy 20-robot fleet is
tens of kilobytes as JSON and a tenth of that packed, and the log keeps one every
`world.snapshot_every` sim seconds. `takeover_point` finds, reading only the tail of
the `simulation` stream, what a new owner restores: the latest snapshot of the
current world, else that world's `WorldStarted` (a re-run from its start).
"""

from __future__ import annotations

import base64
import binascii
import json
import zlib
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

from orchestrator.errors import OrchestratorError
from orchestrator.events import WorldSnapshot, WorldStarted
from orchestrator.store import EventStore, RecordedEvent
from orchestrator.vocabulary import SIMULATION_STREAM

ENCODING = "zlib+base64"


def pack(state: dict[str, Any]) -> dict[str, Any]:
    """A snapshot's state as it is stored in a WorldSnapshot event (canonical JSON, compressed)."""
    text = json.dumps(state, sort_keys=True, separators=(",", ":"), allow_nan=False).encode("utf-8")
    return {"encoding": ENCODING, "bytes": len(text), "data": base64.b64encode(zlib.compress(text, 6)).decode("ascii")}


def unpack(packed: dict[str, Any], where: str) -> dict[str, Any]:
    """The state `pack` stored; OrchestratorError names `where` (the event's position) and what is wrong."""
    if not isinstance(packed, dict) or packed.get("encoding") != ENCODING or not isinstance(packed.get("data"), str):
        raise OrchestratorError(f"{where}: a WorldSnapshot's state must be {{encoding: {ENCODING!r}, data: ...}}")
    try:
        state = json.loads(zlib.decompress(base64.b64decode(packed["data"], validate=True)))
    except (binascii.Error, zlib.error, ValueError) as exc:
        raise OrchestratorError(f"{where}: the WorldSnapshot's state does not unpack: {exc}") from None
    if (
        not isinstance(state, dict)
        or not isinstance(state.get("fleet"), dict)
        or not isinstance(state.get("host"), dict)
    ):
        raise OrchestratorError(f"{where}: the WorldSnapshot's state holds no fleet and host parts")
    return state


@dataclass(frozen=True, slots=True)
class TakeoverPoint:
    """Where a new world owner starts: the current world's latest snapshot, else its start."""

    scenario: str
    seed: int
    record: RecordedEvent  # a WorldSnapshot, or the world's first WorldStarted (re-run from the start)

    @property
    def snapshot(self) -> WorldSnapshot | None:
        return self.record.event if isinstance(self.record.event, WorldSnapshot) else None


def takeover_point(store: EventStore, *, chunk: int = 16) -> TakeoverPoint | None:
    """What the `simulation` stream says a new owner restores (None: the log holds no world).

    Reads the stream backwards in growing chunks and stops at the first snapshot or world
    start it meets, so a takeover reads the same few events at any age of the world. A
    snapshot met before a WorldStarted without `restored_from` is the current world's (a
    new world's start would come after the old world's snapshots).
    """
    return next(takeover_points(store, chunk=chunk), None)


def takeover_points(store: EventStore, *, chunk: int = 16) -> Iterator[TakeoverPoint]:
    """The current world's snapshots, newest first, then its start: where a new owner may restore from,
    in the order to try them (an older one only when a newer one cannot be restored)."""
    upper = store.stream_version(SIMULATION_STREAM)
    while upper > 0:
        lower = max(1, upper - chunk + 1)
        part = [r for r in store.read_stream(SIMULATION_STREAM, lower) if r.stream_version <= upper]
        for record in reversed(part):
            event = record.event
            if isinstance(event, WorldSnapshot):
                yield TakeoverPoint(event.scenario, event.seed, record)
            elif isinstance(event, WorldStarted) and event.restored_from is None:
                yield TakeoverPoint(event.scenario, event.seed, record)
                return
        upper, chunk = lower - 1, chunk * 2


__all__ = ["ENCODING", "TakeoverPoint", "pack", "takeover_point", "takeover_points", "unpack"]
