"""The SQL event store: one implementation on SQLAlchemy 2 Core for SQLite and PostgreSQL.

Every append runs in one transaction that first takes the store's write lock
(SQLite: `BEGIN IMMEDIATE`; PostgreSQL: a transaction-level advisory lock), then
checks the command id and the expected version and assigns positions as
max(position)+1. Because positions are assigned and committed under that lock,
commit order equals position order: a reader never sees position n+1 before n,
and positions have no gaps. What differs between the dialects lives in a small
`Dialect` object (`sqlite.py`, `postgres.py`), not in `if` branches here.
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from typing import Any

import orjson
import sqlalchemy as sa

from orchestrator.errors import ConcurrencyError, EventEncodingError, FencingError
from orchestrator.events import Event, current_decoders, decode_event, encode_event
from orchestrator.store.base import (
    ANY_VERSION,
    EventStore,
    Fence,
    NewEvent,
    RecordedEvent,
    StoreStats,
)
from orchestrator.store.dialect import Dialect

_loads = orjson.loads
_encode_meta = json.JSONEncoder(separators=(",", ":")).encode

_SELECT_COLUMNS = (
    "position, stream_id, stream_version, event_type, schema_version, payload, metadata, sim_time, recorded_at"
)


class SqlEventStore(EventStore):
    """Event store on a SQLAlchemy engine; build it with `orchestrator.store.open_store`."""

    def __init__(self, engine: sa.Engine, dialect: Dialect, url_for_display: str) -> None:
        self._engine = engine
        self._dialect = dialect
        self.url_for_display = url_for_display
        p, j = dialect.placeholder, dialect.json_placeholder
        self._sql_state = (
            f"SELECT (SELECT max(stream_version) FROM events WHERE stream_id = {p}), (SELECT max(position) FROM events)"
        )
        # FOR SHARE on PostgreSQL: a takeover that has the row locked FOR UPDATE makes this
        # wait for its commit, so an append never slips in under an epoch being replaced.
        self._sql_fence = f"SELECT holder, epoch FROM leases WHERE name = {p}{dialect.share_lock}"
        self._sql_command = f"SELECT position FROM events WHERE command_id = {p} ORDER BY position"
        self._sql_insert = (
            "INSERT INTO events (position, stream_id, stream_version, event_type, schema_version, "
            f"payload, metadata, command_id, sim_time, recorded_at) "
            f"VALUES ({p}, {p}, {p}, {p}, {p}, {j}, {j}, {p}, {p}, {p})"
        )
        self._sql_read_all = f"SELECT {_SELECT_COLUMNS} FROM events WHERE position >= {p} ORDER BY position LIMIT {p}"
        self._sql_read_all_unbounded = f"SELECT {_SELECT_COLUMNS} FROM events WHERE position >= {p} ORDER BY position"
        self._sql_read_stream = (
            f"SELECT {_SELECT_COLUMNS} FROM events WHERE stream_id = {p} "
            f"AND stream_version >= {p} ORDER BY stream_version"
        )

    @property
    def engine(self) -> sa.Engine:
        return self._engine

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
        encoded = self._encode(
            events, correlation_id, causation_id, command_id, sim_time, None if fence is None else fence.epoch
        )
        dialect = self._dialect
        raw = self._engine.raw_connection()
        try:
            cursor = raw.cursor()
            try:
                dialect.begin_write(cursor)
                if fence is not None:
                    cursor.execute(self._sql_fence, (fence.lease,))
                    held = cursor.fetchone()
                    if held is None or held[1] != fence.epoch:
                        raise FencingError(
                            f"stream {stream_id!r}: lease {fence.lease!r} epoch {fence.epoch} is no longer "
                            + (
                                "held (no such lease)"
                                if held is None
                                else f"current (epoch {held[1]}, holder {held[0]!r}); nothing appended"
                            )
                        )
                if command_id is not None:
                    cursor.execute(self._sql_command, (command_id,))
                    seen = [row[0] for row in cursor.fetchall()]
                    if seen:
                        dialect.rollback(raw.driver_connection, cursor)
                        return seen
                cursor.execute(self._sql_state, (stream_id,))
                actual, last = cursor.fetchone()  # type: ignore[misc]
                actual = actual or 0
                if expected_version != ANY_VERSION and expected_version != actual:
                    raise ConcurrencyError(stream_id, expected_version, actual)
                first = (last or 0) + 1
                recorded_at = time.time()  # the envelope's wall clock; never used by decisions
                rows = [
                    (
                        first + i,
                        stream_id,
                        actual + 1 + i,
                        event_type,
                        schema_version,
                        payload,
                        meta,
                        command_id,
                        event_sim_time,
                        recorded_at,
                    )
                    for i, (event_type, schema_version, payload, meta, event_sim_time) in enumerate(encoded)
                ]
                if len(rows) == 1:
                    cursor.execute(self._sql_insert, rows[0])
                else:
                    cursor.executemany(self._sql_insert, rows)
                dialect.after_append(cursor, first + len(rows) - 1)
                dialect.commit(raw.driver_connection, cursor)
            except BaseException:
                dialect.rollback(raw.driver_connection, cursor)
                raise
            finally:
                cursor.close()
        finally:
            raw.close()
        return list(range(first, first + len(rows)))

    @staticmethod
    def _encode(
        events: Sequence[Event | NewEvent],
        correlation_id: str | None,
        causation_id: int | None,
        command_id: str | None,
        sim_time: float | None,
        epoch: int | None = None,
    ) -> list[tuple[str, int, str, str, float | None]]:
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
        encoded = []
        for index, item in enumerate(events):
            event: object
            if isinstance(item, NewEvent):
                event, event_sim_time = item.event, item.sim_time
                meta = batch_meta if item.causation_id is None else metadata_text(item.causation_id)
            else:
                event, event_sim_time, meta = item, None, batch_meta
            if not isinstance(event, Event):
                raise EventEncodingError(f"item {index} of the batch is a {type(event).__name__}, not an Event")
            event_type, schema_version, payload = encode_event(event)
            encoded.append(
                (
                    event_type,
                    schema_version,
                    payload,
                    meta,
                    event_sim_time if event_sim_time is not None else sim_time,
                )
            )
        return encoded

    # -- reading -------------------------------------------------------------

    def read_all(self, from_position: int = 1, limit: int | None = None, *, decode: bool = True) -> list[RecordedEvent]:
        if limit is None:
            return self._query(self._sql_read_all_unbounded, (from_position,), decode)
        return self._query(self._sql_read_all, (from_position, limit), decode)

    def read_stream(self, stream_id: str, from_version: int = 1, *, decode: bool = True) -> list[RecordedEvent]:
        return self._query(self._sql_read_stream, (stream_id, from_version), decode)

    def _query(self, sql: str, params: tuple, decode: bool) -> list[RecordedEvent]:
        raw = self._engine.raw_connection()
        try:
            cursor = raw.cursor()
            try:
                cursor.execute(sql, params)
                rows = cursor.fetchall()
            finally:
                cursor.close()
        finally:
            raw.close()
        return self._rows_to_events(rows, decode)

    @staticmethod
    def _rows_to_events(rows: Sequence[Any], decode: bool) -> list[RecordedEvent]:
        # The hot loop of every reader (replay, projection, subscribe): keep it flat.
        out: list[RecordedEvent] = []
        append = out.append
        decoders = current_decoders() if decode else {}
        make = RecordedEvent
        for position, stream_id, version, event_type, schema_version, payload, meta, st, rec in rows:
            if type(payload) is str:
                payload = _loads(payload)
            if type(meta) is str:
                meta = _loads(meta)
            event = None
            if decode:
                fast = decoders.get(event_type)
                if fast is not None and fast[1] == schema_version:
                    kwargs = payload
                    if fast[2]:
                        kwargs = dict(payload)
                        for name, convert in fast[2]:
                            value = kwargs.get(name)
                            if type(value) is list:
                                kwargs[name] = convert(value)
                    try:
                        event = fast[0](kwargs)
                    except TypeError:  # let decode_event name the position and the misfit
                        event = decode_event(event_type, schema_version, payload, position)
                else:
                    event = decode_event(event_type, schema_version, payload, position)
            append(make(position, stream_id, version, event_type, schema_version, payload, meta, st, rec, event))
        return out

    def stream_version(self, stream_id: str) -> int:
        with self._engine.connect() as conn:
            return (
                conn.execute(
                    sa.text("SELECT max(stream_version) FROM events WHERE stream_id = :s"),
                    {"s": stream_id},
                ).scalar()
                or 0
            )

    def last_position(self) -> int:
        with self._engine.connect() as conn:
            return conn.execute(sa.text("SELECT max(position) FROM events")).scalar() or 0

    def stream_ids(self, prefix: str = "") -> list[str]:
        with self._engine.connect() as conn:
            rows = conn.execute(
                sa.text("SELECT DISTINCT stream_id FROM events WHERE stream_id LIKE :p ESCAPE '\\' ORDER BY stream_id"),
                {"p": _like_prefix(prefix)},
            )
            return [r[0] for r in rows]

    def stats(self) -> StoreStats:
        with self._engine.connect() as conn:
            total, last = conn.execute(sa.text("SELECT count(*), coalesce(max(position), 0) FROM events")).one()
            by_type: dict[str, int] = dict(
                conn.execute(
                    sa.text("SELECT event_type, count(*) FROM events GROUP BY event_type ORDER BY event_type")
                ).all()
            )
            streams = conn.execute(sa.text("SELECT stream_id, count(*) FROM events GROUP BY stream_id")).all()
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
        self._engine.dispose()


def _like_prefix(prefix: str) -> str:
    return prefix.replace("\\", "\\\\").replace("%", "\\%").replace("_", "\\_") + "%"
