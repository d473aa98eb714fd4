"""The SQL event store: one implementation on SQLAlchemy 2 Core for SQLite and PostgreSQL.

Every append runs in one transaction that first takes the store's write lock
(SQLite: `BEGIN IMMEDIATE`; PostgreSQL: a transaction-level advisory lock), then
checks the fence, the command id, each stream's expected version and whether the
stream has ended (table `stream_ends`, written by the append that carries a
stream's end event), and assigns positions as max(position)+1. Because positions
are assigned and committed under that lock, commit order equals position order:
a reader never sees position n+1 before n, and positions have no gaps. A batch
across several streams is the same transaction with more rows. What differs
between the dialects lives in a small `Dialect` object (`sqlite.py`,
`postgres.py`), not in `if` branches here; connection handling and error
translation are `connection.py`, row decoding `decoding.py`. Where the dialect
appends in one server-side call (PostgreSQL from revision 0006), that call does the
same steps in the same order, as a transaction of its own (no BEGIN and COMMIT round
trips), and `_write_in_one_call` turns its answer into the same positions and errors.
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterator, Sequence
from typing import Any

import sqlalchemy as sa

from orchestrator.errors import ConcurrencyError, ConfigurationError, EventEncodingError, FencingError, StreamEnded
from orchestrator.events import Event, encode_event, event_class
from orchestrator.store.base import (
    ANY_VERSION,
    EventStore,
    Fence,
    NewEvent,
    RecordedEvent,
    StoreStats,
    StreamAppend,
)
from orchestrator.store.connection import HeldConnection, as_one_transaction, in_transaction, reading
from orchestrator.store.decoding import rows_to_events
from orchestrator.store.dialect import Dialect

_encode_meta = json.JSONEncoder(separators=(",", ":")).encode

_SELECT_COLUMNS = (
    "position, stream_id, stream_version, event_type, schema_version, payload, metadata, sim_time, recorded_at"
)

#: The largest position a 64-bit integer column holds (the window of a page ends there at the latest).
_LAST_POSITION = 2**63 - 1

#: One encoded event: (event_type, schema_version, payload JSON, metadata JSON, sim_time).
Encoded = tuple[str, int, str, str, float | None]


def _ends_stream(event_type: str | None) -> bool:
    cls = event_class(event_type) if event_type is not None else None
    return cls is not None and cls.ends_stream


def _fenced(doing: str, fence: Fence, held: Sequence[Any] | None) -> FencingError:
    """The refusal of an append whose lease epoch is not current; `held` is the lease's (holder, epoch)."""
    return FencingError(
        f"{doing}: lease {fence.lease!r} epoch {fence.epoch} is no longer "
        + (
            "held (no such lease)"
            if held is None
            else f"current (epoch {held[1]}, holder {held[0]!r}); nothing appended"
        )
    )


def _already_written(seen: Sequence[Sequence[Any]], by_stream: bool) -> Any:
    """The positions of an append whose command id is already in the log: (stream, position) rows."""
    if not by_stream:
        return [row[1] for row in seen]
    grouped: dict[str, list[int]] = {}
    for stream, position in seen:
        grouped.setdefault(stream, []).append(position)
    return grouped


def _write_in_one_call(
    dialect: Dialect,
    cursor: Any,
    items: list[tuple[str, int, list[Encoded]]],
    fence: Fence | None,
    command_id: str | None,
    doing: str,
    by_stream: bool,
) -> Any:
    """`SqlEventStore._write`'s work as one server-side call (`Dialect.append_call_sql`): the same checks in
    the same order, the same positions, the same errors."""
    rows = [row for _, _, encoded in items for row in encoded]
    assert dialect.append_call_sql is not None
    fenced = (None if fence is None else fence.lease, None if fence is None else fence.epoch, command_id)
    recorded_at = time.time()  # the envelope's wall clock; never used by decisions
    if len(rows) == 1 and dialect.append_one_call_sql is not None:
        (stream_id, expected, _), row = items[0], rows[0]
        params: tuple = (*fenced, stream_id, expected, *row, _ends_stream(row[0]), recorded_at)
        cursor.execute(dialect.append_one_call_sql, params)
    else:
        params = (
            *fenced,
            [stream_id for stream_id, _, _ in items],
            [expected for _, expected, _ in items],
            [index for index, (_, _, encoded) in enumerate(items, 1) for _ in encoded],
            [offset for _, _, encoded in items for offset in range(1, len(encoded) + 1)],
            *([row[k] for row in rows] for k in range(5)),
            [_ends_stream(row[0]) for row in rows],
            recorded_at,
        )
        cursor.execute(dialect.append_call_sql, params)
    answer = cursor.fetchall()
    outcome, stream_id, number, text = answer[0]
    if outcome == "ok":
        out: dict[str, list[int]] = {}
        start = number
        for sid, _, encoded in items:
            out[sid] = list(range(start, start + len(encoded)))
            start += len(encoded)
        return out if by_stream else out[items[0][0]]
    if outcome == "seen":
        return _already_written([(row[1], row[2]) for row in answer], by_stream)
    if outcome in ("no_lease", "fenced"):
        assert fence is not None
        raise _fenced(doing, fence, None if outcome == "no_lease" else (text, number))
    expected, encoded = next((e, enc) for sid, e, enc in items if sid == stream_id)
    if outcome == "ended":
        raise StreamEnded(stream_id, text, number, encoded[0][0])
    if outcome == "conflict":
        raise ConcurrencyError(stream_id, expected, number)
    raise AssertionError(f"{doing}: the append call answered {outcome!r}")


class SqlEventStore(EventStore):
    """Event store on a SQLAlchemy engine; build it with `orchestrator.store.open_store`."""

    def __init__(self, engine: sa.Engine, dialect: Dialect, url_for_display: str) -> None:
        self._engine = engine
        self._dialect = dialect
        self.url_for_display = url_for_display
        self._writer = (
            HeldConnection(engine, dialect, autocommit=dialect.appends_in_one_call)
            if dialect.single_writer or dialect.appends_in_one_call
            else None
        )
        p, j = dialect.placeholder, dialect.json_placeholder
        # The newest position, the stream's version, and its end if it has ended: three index probes.
        self._sql_state = (
            "SELECT (SELECT max(position) FROM events), "
            f"(SELECT max(stream_version) FROM events WHERE stream_id = {p}), "
            f"(SELECT event_type FROM stream_ends WHERE stream_id = {p}), "
            f"(SELECT position FROM stream_ends WHERE stream_id = {p})"
        )
        self._sql_end = f"INSERT INTO stream_ends (stream_id, position, event_type) VALUES ({p}, {p}, {p})"
        # FOR SHARE on PostgreSQL: a takeover that has the row locked FOR UPDATE makes this
        # wait for its commit, so an append never slips in under an epoch being replaced.
        self._sql_fence = f"SELECT holder, epoch FROM leases WHERE name = {p}{dialect.share_lock}"
        self._sql_command = f"SELECT stream_id, position FROM events WHERE command_id = {p} ORDER BY position"
        self._sql_insert = (
            "INSERT INTO events (position, stream_id, stream_version, event_type, schema_version, "
            f"payload, metadata, command_id, sim_time, recorded_at) "
            f"VALUES ({p}, {p}, {p}, {p}, {p}, {j}, {j}, {p}, {p}, {p})"
        )
        # A page is a window of positions (they have no gaps) as well as a LIMIT: with both bounds
        # PostgreSQL plans an index range scan whatever its statistics say. With the lower bound alone,
        # a table it has not analysed since it grew gets a full scan and sort for every page.
        self._sql_read_all = f"SELECT {_SELECT_COLUMNS} FROM events WHERE position >= {p} AND position <= {p} ORDER BY position LIMIT {p}"
        self._sql_read_all_unbounded = f"SELECT {_SELECT_COLUMNS} FROM events WHERE position >= {p} ORDER BY position"
        self._sql_read_stream = (
            f"SELECT {_SELECT_COLUMNS} FROM events WHERE stream_id = {p} "
            f"AND stream_version >= {p} ORDER BY stream_version"
        )
        self._sql_stream_version = f"SELECT max(stream_version) FROM events WHERE stream_id = {p}"
        self._sql_stream_ids = (
            f"SELECT DISTINCT stream_id FROM events WHERE stream_id LIKE {p} ESCAPE '\\' ORDER BY stream_id"
        )

    @property
    def engine(self) -> sa.Engine:
        return self._engine

    @property
    def dialect(self) -> Dialect:
        return self._dialect

    @property
    def dialect_name(self) -> str:
        return self._dialect.name

    # -- writing -------------------------------------------------------------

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
        if not events:
            return []
        epoch = None if fence is None else fence.epoch
        encoded = self._encode(stream_id, events, correlation_id, causation_id, command_id, sim_time, epoch)
        positions: list[int] = self._write(
            [(stream_id, expected_version, encoded)], fence, command_id, f"append to {stream_id!r}"
        )
        return positions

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
        epoch = None if fence is None else fence.epoch
        streams = [item[0] for item in items]
        if len(set(streams)) != len(streams):
            twice = sorted({s for s in streams if streams.count(s) > 1})
            raise ConfigurationError(f"append_batch: stream {twice[0]!r} appears twice; give each stream once")
        work = [
            (
                stream_id,
                expected,
                self._encode(stream_id, events, correlation_id, causation_id, command_id, sim_time, epoch),
            )
            for stream_id, expected, events in items
        ]
        nonempty = [w for w in work if w[2]]
        if not nonempty:
            return [[] for _ in items]
        doing = f"append to {', '.join(repr(w[0]) for w in nonempty)}"
        written = self._write(nonempty, fence, command_id, doing, by_stream=True)
        assert isinstance(written, dict)
        return [written.get(stream_id, []) for stream_id in streams]

    def _write(
        self,
        items: list[tuple[str, int, list[Encoded]]],
        fence: Fence | None,
        command_id: str | None,
        doing: str,
        *,
        by_stream: bool = False,
    ) -> Any:
        """Append encoded `items` in one transaction: positions (flat, or by stream with `by_stream`)."""
        dialect = self._dialect
        state_sql, insert_sql = self._sql_state, self._sql_insert

        def work(cursor: Any) -> Any:
            if fence is not None:
                cursor.execute(self._sql_fence, (fence.lease,))
                held = cursor.fetchone()
                if held is None or held[1] != fence.epoch:
                    raise _fenced(doing, fence, held)
            if command_id is not None:
                cursor.execute(self._sql_command, (command_id,))
                seen = cursor.fetchall()
                if seen:
                    return _already_written(seen, by_stream)
            rows: list[tuple] = []
            out: dict[str, list[int]] = {}
            first = 0
            recorded_at = time.time()  # the envelope's wall clock; never used by decisions
            ends: list[tuple[str, int, str]] = []
            for stream_id, expected_version, encoded in items:
                cursor.execute(state_sql, (stream_id, stream_id, stream_id))
                last, actual, ended_by, ended_at = cursor.fetchone()
                if ended_by is not None:
                    raise StreamEnded(stream_id, ended_by, ended_at, encoded[0][0])
                actual = actual or 0
                if expected_version != ANY_VERSION and expected_version != actual:
                    raise ConcurrencyError(stream_id, expected_version, actual)
                if not first:
                    first = (last or 0) + 1
                start = first + len(rows)
                for i, (t, v, payload, meta, st) in enumerate(encoded):
                    rows.append(
                        (start + i, stream_id, actual + 1 + i, t, v, payload, meta, command_id, st, recorded_at)
                    )
                    if _ends_stream(t):
                        ends.append((stream_id, start + i, t))
                out[stream_id] = list(range(start, start + len(encoded)))
            if len(rows) == 1:
                cursor.execute(insert_sql, rows[0])
            else:
                cursor.executemany(insert_sql, rows)
            for end in ends:
                cursor.execute(self._sql_end, end)
            dialect.after_append(cursor, first + len(rows) - 1)
            return out if by_stream else out[items[0][0]]

        writer = self._writer
        if dialect.appends_in_one_call and writer is not None:  # held in autocommit for the call
            # The call takes the write lock and does every check and write: it is the whole transaction.
            return as_one_transaction(
                self._engine,
                dialect,
                lambda cursor: _write_in_one_call(dialect, cursor, items, fence, command_id, doing, by_stream),
                url=self.url_for_display,
                doing=doing,
                held=writer,
            )
        return in_transaction(
            self._engine, dialect, dialect.begin_write, work, url=self.url_for_display, doing=doing, held=writer
        )

    @staticmethod
    def _encode(
        stream_id: str,
        events: Sequence[Event | NewEvent],
        correlation_id: str | None,
        causation_id: int | None,
        command_id: str | None,
        sim_time: float | None,
        epoch: int | None = None,
    ) -> list[Encoded]:
        def metadata_text(cause: int | None) -> str:
            meta: dict[str, Any] = {}
            if correlation_id is not None:
                meta["correlation_id"] = correlation_id
            if cause is not None:
                meta["causation_id"] = cause
            if command_id is not None:
                meta["command_id"] = command_id
            if epoch is not None:  # which lease holder wrote it (the audit's "which worker")
                meta["epoch"] = epoch
            return _encode_meta(meta)

        batch_meta = metadata_text(causation_id)
        encoded: list[Encoded] = []
        ended: str | None = None
        for index, item in enumerate(events):
            event: object
            if isinstance(item, NewEvent):
                event, event_sim_time = item.event, item.sim_time
                meta = batch_meta if item.causation_id is None else metadata_text(item.causation_id)
            else:
                event, event_sim_time, meta = item, None, batch_meta
            if not isinstance(event, Event):
                raise EventEncodingError(f"item {index} of the batch is a {type(event).__name__}, not an Event")
            if type(event).ends_stream:
                if ended is not None:
                    raise StreamEnded(stream_id, ended, None, type(event).event_type)
                ended = type(event).event_type
            event_type, schema_version, payload = encode_event(event)
            encoded.append(
                (event_type, schema_version, payload, meta, event_sim_time if event_sim_time is not None else sim_time)
            )
        return encoded

    # -- reading -------------------------------------------------------------

    def read_all(self, from_position: int = 1, limit: int | None = None, *, decode: bool = True) -> list[RecordedEvent]:
        if limit is not None and limit < 0:
            raise ConfigurationError(f"read_all: limit {limit} must be >= 0")
        start = max(from_position, 1)  # positions start at 1: a window from below 1 would hold fewer
        if limit is None:
            return self._query(self._sql_read_all_unbounded, (start,), decode, "read the log")
        last = min(start + limit - 1, _LAST_POSITION)
        return self._query(self._sql_read_all, (start, last, limit), decode, "read the log")

    def read_stream(self, stream_id: str, from_version: int = 1, *, decode: bool = True) -> list[RecordedEvent]:
        return self._query(self._sql_read_stream, (stream_id, from_version), decode, f"read {stream_id!r}")

    def _query(self, sql: str, params: tuple, decode: bool, doing: str) -> list[RecordedEvent]:
        def work(cursor: Any) -> list[RecordedEvent]:
            cursor.execute(sql, params)
            return rows_to_events(_fetched(cursor), decode)

        return reading(self._engine, self._dialect, work, url=self.url_for_display, doing=doing)

    def _scalar(self, sql: str, params: tuple, doing: str) -> Any:
        def work(cursor: Any) -> Any:
            cursor.execute(sql, params)
            row = cursor.fetchone()
            return None if row is None else row[0]

        return reading(self._engine, self._dialect, work, url=self.url_for_display, doing=doing)

    def stream_version(self, stream_id: str) -> int:
        return self._scalar(self._sql_stream_version, (stream_id,), f"read the version of {stream_id!r}") or 0

    def last_position(self) -> int:
        return self._scalar("SELECT max(position) FROM events", (), "read the last position") or 0

    def stream_ids(self, prefix: str = "") -> list[str]:
        def work(cursor: Any) -> list[str]:
            cursor.execute(self._sql_stream_ids, (_like_prefix(prefix),))
            return [row[0] for row in cursor.fetchall()]

        return reading(self._engine, self._dialect, work, url=self.url_for_display, doing="list the streams")

    def stats(self) -> StoreStats:
        def work(cursor: Any) -> tuple:
            cursor.execute("SELECT count(*), coalesce(max(position), 0) FROM events")
            total, last = cursor.fetchone()
            cursor.execute("SELECT event_type, count(*) FROM events GROUP BY event_type ORDER BY event_type")
            by_type = dict(cursor.fetchall())
            cursor.execute("SELECT stream_id, count(*) FROM events GROUP BY stream_id")
            return total, last, by_type, cursor.fetchall()

        total, last, by_type, streams = reading(
            self._engine, self._dialect, work, url=self.url_for_display, doing="count the log"
        )
        by_kind: dict[str, int] = {}
        for stream_id, count in streams:
            kind = stream_id.split("-", 1)[0]
            by_kind[kind] = by_kind.get(kind, 0) + count
        return StoreStats(
            events=total,
            streams=len(streams),
            last_position=last,
            by_type=by_type,
            by_stream_kind=dict(sorted(by_kind.items())),
        )

    def wait_for_events(self, after_position: int, timeout: float) -> None:
        self._dialect.wait_for_events(self, after_position, timeout)

    def close(self) -> None:
        self._dialect.close()
        if self._writer is not None:
            self._writer.close()
        self._engine.dispose()


def _fetched(cursor: Any, size: int = 2_000) -> Iterator[Any]:
    """The cursor's rows, fetched `size` at a time: psycopg builds a chunk's rows in one C call where
    iterating builds each in a Python-level `__next__`; sqlite3 is as fast either way."""
    while chunk := cursor.fetchmany(size):
        yield from chunk


def _like_prefix(prefix: str) -> str:
    return prefix.replace("\\", "\\\\").replace("%", "\\%").replace("_", "\\_") + "%"
