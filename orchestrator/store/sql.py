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

import sqlalchemy as sa

from orchestrator.errors import ConcurrencyError, EventEncodingError
from orchestrator.events import Event, decode_event, encode_event
from orchestrator.store.base import (
    ANY_VERSION,
    EventStore,
    NewEvent,
    RecordedEvent,
    StoreStats,
)
from orchestrator.store.dialect import Dialect
from orchestrator.store.schema import events as events_table

_loads = json.loads

_SELECT_COLUMNS = (
    "position, stream_id, stream_version, event_type, schema_version, "
    "payload, metadata, sim_time, recorded_at"
)


class SqlEventStore(EventStore):
    """Event store on a SQLAlchemy engine; build it with `orchestrator.store.open_store`."""

    def __init__(self, engine: sa.Engine, dialect: Dialect, url_for_display: str) -> None:
        self._engine = engine
        self._dialect = dialect
        self.url_for_display = url_for_display
        self._insert = events_table.insert()
        self._read_all_sql = sa.text(
            f"SELECT {_SELECT_COLUMNS} FROM events WHERE position >= :p "
            "ORDER BY position LIMIT :n"
        )
        self._read_all_unbounded_sql = sa.text(
            f"SELECT {_SELECT_COLUMNS} FROM events WHERE position >= :p ORDER BY position"
        )
        self._read_stream_sql = sa.text(
            f"SELECT {_SELECT_COLUMNS} FROM events WHERE stream_id = :s "
            "AND stream_version >= :v ORDER BY stream_version"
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
    ) -> list[int]:
        if not events:
            return []
        encoded = self._encode(events, correlation_id, causation_id, command_id, sim_time)
        with self._dialect.write_transaction(self._engine) as conn:
            if command_id is not None:
                seen = conn.execute(
                    sa.text(
                        "SELECT position FROM events WHERE command_id = :c ORDER BY position"
                    ),
                    {"c": command_id},
                ).scalars().all()
                if seen:
                    return list(seen)
            actual = conn.execute(
                sa.text("SELECT max(stream_version) FROM events WHERE stream_id = :s"),
                {"s": stream_id},
            ).scalar() or 0
            if expected_version != ANY_VERSION and expected_version != actual:
                raise ConcurrencyError(stream_id, expected_version, actual)
            first = (conn.execute(sa.text("SELECT max(position) FROM events")).scalar() or 0) + 1
            recorded_at = time.time()  # wall clock for the envelope only; never used by decisions
            rows = [
                {
                    "position": first + i,
                    "stream_id": stream_id,
                    "stream_version": actual + 1 + i,
                    "event_type": event_type,
                    "schema_version": schema_version,
                    "payload": payload,
                    "metadata": meta,
                    "command_id": command_id,
                    "sim_time": event_sim_time,
                    "recorded_at": recorded_at,
                }
                for i, (event_type, schema_version, payload, meta, event_sim_time) in enumerate(
                    encoded
                )
            ]
            conn.execute(self._insert, rows)
            self._dialect.after_append(conn, first + len(rows) - 1)
        return list(range(first, first + len(rows)))

    @staticmethod
    def _encode(
        events: Sequence[Event | NewEvent],
        correlation_id: str | None,
        causation_id: int | None,
        command_id: str | None,
        sim_time: float | None,
    ) -> list[tuple[str, int, str, str, float | None]]:
        encoded = []
        for index, item in enumerate(events):
            if isinstance(item, NewEvent):
                event, event_sim_time, cause = item.event, item.sim_time, item.causation_id
            else:
                event, event_sim_time, cause = item, None, None
            if not isinstance(event, Event):
                raise EventEncodingError(
                    f"item {index} of the batch is a {type(event).__name__}, not an Event"
                )
            event_type, schema_version, payload = encode_event(event)
            meta: dict[str, Any] = {}
            if correlation_id is not None:
                meta["correlation_id"] = correlation_id
            cause = cause if cause is not None else causation_id
            if cause is not None:
                meta["causation_id"] = cause
            if command_id is not None:
                meta["command_id"] = command_id
            encoded.append(
                (
                    event_type,
                    schema_version,
                    payload,
                    json.dumps(meta, separators=(",", ":")),
                    event_sim_time if event_sim_time is not None else sim_time,
                )
            )
        return encoded

    # -- reading -------------------------------------------------------------

    def read_all(
        self, from_position: int = 1, limit: int | None = None, *, decode: bool = True
    ) -> list[RecordedEvent]:
        with self._engine.connect() as conn:
            if limit is None:
                result = conn.execute(self._read_all_unbounded_sql, {"p": from_position})
            else:
                result = conn.execute(self._read_all_sql, {"p": from_position, "n": limit})
            return self._rows_to_events(result.fetchall(), decode)

    def read_stream(
        self, stream_id: str, from_version: int = 1, *, decode: bool = True
    ) -> list[RecordedEvent]:
        with self._engine.connect() as conn:
            result = conn.execute(self._read_stream_sql, {"s": stream_id, "v": from_version})
            return self._rows_to_events(result.fetchall(), decode)

    @staticmethod
    def _rows_to_events(rows: Sequence[Any], decode: bool) -> list[RecordedEvent]:
        out = []
        append = out.append
        for position, stream_id, version, event_type, schema_version, payload, meta, st, rec in rows:
            if type(payload) is str:
                payload = _loads(payload)
            if type(meta) is str:
                meta = _loads(meta)
            append(
                RecordedEvent(
                    position,
                    stream_id,
                    version,
                    event_type,
                    schema_version,
                    payload,
                    meta,
                    st,
                    rec,
                    decode_event(event_type, schema_version, payload, position) if decode else None,
                )
            )
        return out

    def stream_version(self, stream_id: str) -> int:
        with self._engine.connect() as conn:
            return conn.execute(
                sa.text("SELECT max(stream_version) FROM events WHERE stream_id = :s"),
                {"s": stream_id},
            ).scalar() or 0

    def last_position(self) -> int:
        with self._engine.connect() as conn:
            return conn.execute(sa.text("SELECT max(position) FROM events")).scalar() or 0

    def stream_ids(self, prefix: str = "") -> list[str]:
        with self._engine.connect() as conn:
            rows = conn.execute(
                sa.text(
                    "SELECT DISTINCT stream_id FROM events WHERE stream_id LIKE :p ESCAPE '\\' "
                    "ORDER BY stream_id"
                ),
                {"p": _like_prefix(prefix)},
            )
            return [r[0] for r in rows]

    def stats(self) -> StoreStats:
        with self._engine.connect() as conn:
            total, last = conn.execute(
                sa.text("SELECT count(*), coalesce(max(position), 0) FROM events")
            ).one()
            by_type = dict(
                conn.execute(
                    sa.text(
                        "SELECT event_type, count(*) FROM events GROUP BY event_type "
                        "ORDER BY event_type"
                    )
                ).all()
            )
            streams = conn.execute(
                sa.text("SELECT stream_id, count(*) FROM events GROUP BY stream_id")
            ).all()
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


