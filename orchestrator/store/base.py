"""The event store contract: what every backend does, and the envelope it returns.

An `EventStore` appends events to streams under optimistic concurrency and
idempotent command ids, and reads them back in global position order. It is
not a projection engine: folding events into state is the caller's business.

Every backend also keeps these rules inside the append's transaction: a stream
whose last event ends it (`Event.ends_stream`) takes no further event
(StreamEnded); `append_batch` writes to several streams at once or not at all.
Infrastructure errors surface as StoreUnavailable (`faults.py`), which
`retry.py` retries for operations that are safe to repeat.
"""

from __future__ import annotations

import abc
import threading
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

from orchestrator.events import Event

#: `expected_version` meaning "do not check the stream's version".
ANY_VERSION = -1
#: `expected_version` of a stream that has no event yet.
NO_STREAM = 0


@dataclass(frozen=True, slots=True)
class NewEvent:
    """An event to append, with what the envelope needs beyond the event itself."""

    event: Event
    sim_time: float | None = None
    causation_id: int | None = None


@dataclass(frozen=True, slots=True)
class Fence:
    """An append's claim to hold lease `lease` at `epoch`; the store refuses it once the epoch moved on."""

    lease: str
    epoch: int


class StreamAppend(NamedTuple):
    """One stream's part of `EventStore.append_batch`: its events and the version it must be at."""

    stream_id: str
    expected_version: int
    events: Sequence[Event | NewEvent]


class RecordedEvent(NamedTuple):
    """A stored event and its envelope. `event` is None when read with `decode=False`.

    A named tuple rather than a dataclass: reading the log builds one per row, and
    tuple construction is several times cheaper.
    """

    position: int
    stream_id: str
    stream_version: int
    event_type: str
    schema_version: int
    payload: dict[str, Any]
    metadata: dict[str, Any]
    sim_time: float | None
    recorded_at: float
    event: Event | None

    @property
    def correlation_id(self) -> str | None:
        return self.metadata.get("correlation_id")

    @property
    def causation_id(self) -> int | None:
        return self.metadata.get("causation_id")

    @property
    def command_id(self) -> str | None:
        return self.metadata.get("command_id")


@dataclass(frozen=True, slots=True)
class StoreStats:
    """Counts for `amrorch events stats`."""

    events: int
    streams: int
    last_position: int
    by_type: dict[str, int]
    by_stream_kind: dict[str, int]


class EventStore(abc.ABC):
    """Append-only event log with streams, global positions and live subscription."""

    url_for_display: str

    @abc.abstractmethod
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
        """Append events to a stream atomically; return their global positions.

        `expected_version` is the stream's current version (NO_STREAM for a new
        stream, ANY_VERSION to skip the check); a mismatch raises ConcurrencyError
        and writes nothing. A `command_id` seen before returns the first call's
        positions and writes nothing. `sim_time` is the default for events given
        without their own. With a `fence`, the append is refused (FencingError,
        nothing written) unless that lease is still at that epoch; its events carry
        the epoch in their metadata (`epoch`), so the log says which holder wrote them.
        A stream that has ended takes nothing more, and an end event must be the last
        event of its append: StreamEnded, nothing written.
        """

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
        """Append to several streams in one transaction: all of it or nothing; positions per item.

        `items` are (stream_id, expected_version, events), each stream at most once; their
        events get consecutive positions in item order. Every item's version is checked as
        `append` checks it (ConcurrencyError, StreamEnded), the fence once; any failure writes
        nothing for any stream. A `command_id` seen before returns the first call's positions
        (per item, by stream) and writes nothing, so a batch with a command id is safe to
        retry. Items without events are skipped (their list is empty, their version unchecked).

        Every backend implements it (SQL, the replay's MemoryLog); the base raises for a
        wrapper that does not forward it yet.
        """
        raise NotImplementedError(f"{type(self).__name__} has no atomic multi-stream append (append_batch)")

    @abc.abstractmethod
    def read_stream(self, stream_id: str, from_version: int = 1, *, decode: bool = True) -> list[RecordedEvent]:
        """Events of one stream with stream_version >= from_version, in version order."""

    @abc.abstractmethod
    def read_all(self, from_position: int = 1, limit: int | None = None, *, decode: bool = True) -> list[RecordedEvent]:
        """Events with position >= from_position in strict position order, at most `limit`."""

    @abc.abstractmethod
    def stream_version(self, stream_id: str) -> int:
        """Current version of a stream (NO_STREAM if it has no events)."""

    @abc.abstractmethod
    def last_position(self) -> int:
        """Position of the newest event, 0 for an empty store."""

    @abc.abstractmethod
    def stream_ids(self, prefix: str = "") -> list[str]:
        """Ids of the streams starting with `prefix`, sorted."""

    @abc.abstractmethod
    def stats(self) -> StoreStats:
        """Counts by event type and stream kind."""

    @abc.abstractmethod
    def wait_for_events(self, after_position: int, timeout: float) -> None:
        """Block until an event after `after_position` may exist, or `timeout` passes."""

    @abc.abstractmethod
    def close(self) -> None:
        """Release connections."""

    def subscribe(
        self,
        from_position: int = 1,
        *,
        batch_size: int = 1000,
        stop: threading.Event | None = None,
        idle_timeout: float = 1.0,
        decode: bool = True,
    ) -> Iterator[RecordedEvent]:
        """Catch up from `from_position`, then deliver new events live, each once, in order.

        Runs until `stop` is set. Readers never see position n+1 before n: the
        store assigns positions in commit order (see the backend module).
        """
        position = from_position
        while stop is None or not stop.is_set():
            batch = self.read_all(position, batch_size, decode=decode)
            if batch:
                yield from batch
                position = batch[-1].position + 1
                continue
            self.wait_for_events(position - 1, idle_timeout)

    def __enter__(self) -> EventStore:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()
