"""An in-memory event log that a replayed or what-if mission writes to instead of the real log.

It keeps the EventStore contract (streams, versions, global positions, command
ids) in plain lists, and hands every append to an optional observer, which is how
a replay compares decisions as they are made. It is scratch space: nothing is
durable, and a replay never writes into the log it verifies.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from orchestrator.errors import ConcurrencyError
from orchestrator.events import Event, event_payload
from orchestrator.store import ANY_VERSION, EventStore, Fence, NewEvent, RecordedEvent
from orchestrator.store.base import StoreStats

#: Called with (stream_id, [(event, sim_time)]) before an append is written.
AppendObserver = Callable[[str, list[tuple[Event, float | None]]], None]


class MemoryLog(EventStore):
    """EventStore in memory (see module docstring); `observer` sees each append first."""

    url_for_display = "memory://replay"

    def __init__(self, observer: AppendObserver | None = None) -> None:
        self.observer = observer
        self.records: list[RecordedEvent] = []
        self._streams: dict[str, list[RecordedEvent]] = {}
        self._commands: dict[str, list[int]] = {}

    def append(
        self,
        stream_id: str,
        events: Sequence[Event | NewEvent],
        expected_version: int,
        command_id: str | None = None,
        *,
        correlation_id: str | None = None,
        causation_id: int | None = None,
        sim_time: float | None = None,
        fence: Fence | None = None,
    ) -> list[int]:
        if command_id is not None and command_id in self._commands:
            return self._commands[command_id]
        stream = self._streams.get(stream_id)
        if stream is None:
            stream = self._streams[stream_id] = []
        if expected_version != ANY_VERSION and expected_version != len(stream):
            raise ConcurrencyError(stream_id, expected_version, len(stream))
        items = [
            (e.event, sim_time if e.sim_time is None else e.sim_time) if isinstance(e, NewEvent) else (e, sim_time)
            for e in events
        ]
        if self.observer is not None:
            self.observer(stream_id, items)
        records = self.records
        first = len(records) + 1
        for event, at in items:
            record = RecordedEvent(
                len(records) + 1,
                stream_id,
                len(stream) + 1,
                event.event_type,
                event.schema_version,
                event_payload(event),
                {"correlation_id": correlation_id, "causation_id": causation_id},
                at,
                0.0,
                event,
            )
            records.append(record)
            stream.append(record)
        positions = list(range(first, len(records) + 1))
        if command_id is not None:
            self._commands[command_id] = positions
        return positions

    def read_stream(self, stream_id: str, from_version: int = 1, *, decode: bool = True) -> list[RecordedEvent]:
        stream = self._streams.get(stream_id)
        if stream is None or len(stream) < from_version:
            return []  # what a runner asks every tick: nothing new
        return stream[max(from_version, 1) - 1 :]

    def read_all(self, from_position: int = 1, limit: int | None = None, *, decode: bool = True) -> list[RecordedEvent]:
        start = max(from_position, 1) - 1
        return self.records[start : None if limit is None else start + limit]

    def stream_version(self, stream_id: str) -> int:
        return len(self._streams.get(stream_id, ()))

    def last_position(self) -> int:
        return len(self.records)

    def stream_ids(self, prefix: str = "") -> list[str]:
        return sorted(s for s in self._streams if s.startswith(prefix))

    def stats(self) -> StoreStats:
        by_type: dict[str, int] = {}
        by_kind: dict[str, int] = {}
        for r in self.records:
            by_type[r.event_type] = by_type.get(r.event_type, 0) + 1
            kind = r.stream_id.split("-", 1)[0]
            by_kind[kind] = by_kind.get(kind, 0) + 1
        return StoreStats(len(self.records), len(self._streams), len(self.records), by_type, by_kind)

    def wait_for_events(self, after_position: int, timeout: float) -> None:
        return None  # nothing appends concurrently to a replay's scratch log

    def close(self) -> None:
        return None


__all__ = ["AppendObserver", "MemoryLog"]
