"""An in-memory event log that a replayed or what-if mission writes to instead of the real log.

It keeps the EventStore contract (streams, versions, global positions, command
ids) in plain lists, and hands every append to an optional observer, which is how
a replay compares decisions as they are made. It is scratch space: nothing is
durable, and a replay never writes into the log it verifies.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from orchestrator.errors import ConcurrencyError, ConfigurationError, EventEncodingError, StreamEnded
from orchestrator.events import Event, event_payload
from orchestrator.store import ANY_VERSION, EventStore, Fence, NewEvent, RecordedEvent, StreamAppend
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
        self._commands: dict[str, list[RecordedEvent]] = {}
        #: stream -> (end event type, position) of the streams that have ended
        self._ended: dict[str, tuple[str, int]] = {}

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
            return [r.position for r in self._commands[command_id]]
        if not events:
            return []
        meta = _metadata(correlation_id, causation_id, command_id, fence)
        staged = [self._stage(stream_id, expected_version, events, sim_time, meta)]
        return self._commit(staged, command_id)[0]

    def append_batch(
        self,
        items: Sequence[StreamAppend | tuple[str, int, Sequence[Event | NewEvent]]],
        *,
        fence: Fence | None = None,
        command_id: str | None = None,
        correlation_id: str | None = None,
        causation_id: int | None = None,
        sim_time: float | None = None,
    ) -> list[list[int]]:
        streams = [item[0] for item in items]
        if len(set(streams)) != len(streams):
            twice = sorted({s for s in streams if streams.count(s) > 1})
            raise ConfigurationError(f"append_batch: stream {twice[0]!r} appears twice; give each stream once")
        if command_id is not None and command_id in self._commands:
            by_stream: dict[str, list[int]] = {}
            for r in self._commands[command_id]:
                by_stream.setdefault(r.stream_id, []).append(r.position)
            return [by_stream.get(s, []) for s in streams]
        meta = _metadata(correlation_id, causation_id, command_id, fence)
        # Every check first, so a failure in any stream leaves every stream unwritten.
        staged = [self._stage(s, expected, events, sim_time, meta) for s, expected, events in items if events]
        written = dict(zip([s[0] for s in staged], self._commit(staged, command_id)))
        return [written.get(s, []) for s in streams]

    def _stage(
        self,
        stream_id: str,
        expected_version: int,
        events: Sequence[Event | NewEvent],
        sim_time: float | None,
        meta: dict[str, Any],
    ) -> tuple[str, list[tuple[Event, float | None, dict[str, Any]]]]:
        """Check one stream's part of an append; (stream_id, [(event, sim_time, metadata)])."""
        stream = self._streams.get(stream_id, ())
        ended = self._ended.get(stream_id)
        if ended is not None:
            raise StreamEnded(stream_id, ended[0], ended[1], _type_name(events[0]))
        if expected_version != ANY_VERSION and expected_version != len(stream):
            raise ConcurrencyError(stream_id, expected_version, len(stream))
        items: list[tuple[Event, float | None, dict[str, Any]]] = []
        end: str | None = None
        for index, e in enumerate(events):
            if isinstance(e, NewEvent):
                event, at = e.event, sim_time if e.sim_time is None else e.sim_time
                event_meta = meta if e.causation_id is None else {**meta, "causation_id": e.causation_id}
            else:
                event, at, event_meta = e, sim_time, meta
            if not isinstance(event, Event):
                raise EventEncodingError(f"item {index} of the batch is a {type(event).__name__}, not an Event")
            if type(event).ends_stream:
                if end is not None:
                    raise StreamEnded(stream_id, end, None, event.event_type)
                end = event.event_type
            items.append((event, at, event_meta))
        return stream_id, items

    def _commit(
        self, staged: list[tuple[str, list[tuple[Event, float | None, dict[str, Any]]]]], command_id: str | None
    ) -> list[list[int]]:
        if self.observer is not None:
            for stream_id, items in staged:
                self.observer(stream_id, [(event, at) for event, at, _ in items])
        records = self.records
        out: list[list[int]] = []
        written: list[RecordedEvent] = []
        for stream_id, items in staged:
            stream = self._streams.get(stream_id)
            if stream is None:
                stream = self._streams[stream_id] = []
            positions = []
            for event, at, meta in items:
                record = RecordedEvent(
                    len(records) + 1,
                    stream_id,
                    len(stream) + 1,
                    event.event_type,
                    event.schema_version,
                    event_payload(event),
                    meta,
                    at,
                    0.0,
                    event,
                )
                records.append(record)
                stream.append(record)
                written.append(record)
                positions.append(record.position)
                if type(event).ends_stream:
                    self._ended[stream_id] = (event.event_type, record.position)
            out.append(positions)
        if command_id is not None:
            self._commands[command_id] = written
        return out

    def read_stream(self, stream_id: str, from_version: int = 1, *, decode: bool = True) -> list[RecordedEvent]:
        stream = self._streams.get(stream_id)
        if stream is None or len(stream) < from_version:
            return []  # what a runner asks every tick: nothing new
        return stream[max(from_version, 1) - 1 :]

    def read_all(self, from_position: int = 1, limit: int | None = None, *, decode: bool = True) -> list[RecordedEvent]:
        if limit is not None and limit < 0:
            raise ConfigurationError(f"read_all: limit {limit} must be >= 0")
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


def _metadata(
    correlation_id: str | None, causation_id: int | None, command_id: str | None, fence: Fence | None
) -> dict[str, Any]:
    """The envelope metadata the SQL store writes: only the keys that have a value."""
    meta: dict[str, Any] = {}
    if correlation_id is not None:
        meta["correlation_id"] = correlation_id
    if causation_id is not None:
        meta["causation_id"] = causation_id
    if command_id is not None:
        meta["command_id"] = command_id
    if fence is not None:
        meta["epoch"] = fence.epoch
    return meta


def _type_name(item: Event | NewEvent) -> str:
    event = item.event if isinstance(item, NewEvent) else item
    return type(event).__name__


__all__ = ["AppendObserver", "MemoryLog"]
