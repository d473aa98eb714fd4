"""PostgreSQL backend (psycopg 3): advisory write lock, LISTEN/NOTIFY for live readers.

Commit order on PostgreSQL is not sequence order, so a plain sequence lets a
reader see position n+1 committed before n. Every append therefore takes a
transaction-level advisory lock before it assigns positions; the lock is held
until commit, and PostgreSQL makes the commit visible before it releases the
lock, so the next writer's positions always follow a visible predecessor.
Live readers LISTEN on a channel each append NOTIFYs; polling is the fallback.
Each worker's session advisory lock says it is alive (`presence.py`). From schema
revision 0006 an append is one call of `amrorch_append` (lock, checks, rows and
notification on the server), its rows passed as binary arrays.
"""

from __future__ import annotations

import contextlib
import select
import threading
from typing import TYPE_CHECKING, Any

import psycopg
import sqlalchemy as sa
from psycopg.types.string import TextLoader

from orchestrator.store.dialect import Dialect
from orchestrator.store.presence import ABSENT_SQL, SessionPresence

if TYPE_CHECKING:
    from orchestrator.store.sql import SqlEventStore

#: Advisory lock key of the event store's write lock ("amrorch" in ASCII, truncated).
WRITE_LOCK_KEY = 0x616D726F7263
NOTIFY_CHANNEL = "amrorch_events"


class PostgresDialect(Dialect):
    name = "postgresql"
    placeholder = "%s"
    json_placeholder = "%s::jsonb"
    share_lock = " FOR SHARE"
    now_sql = "extract(epoch from clock_timestamp())::float8"
    skip_locked = " FOR UPDATE SKIP LOCKED"
    absent_sql = ABSENT_SQL

    def __init__(self, conninfo: str) -> None:
        self._conninfo = conninfo
        self._local = threading.local()
        self._listeners: list[psycopg.Connection] = []
        self._lock = threading.Lock()

    @staticmethod
    def configure(engine: sa.Engine) -> None:
        """Hand JSONB back as text on every connection: the store parses it with orjson, several
        times faster than the driver's json.loads."""

        @sa.event.listens_for(engine, "connect")
        def _on_connect(dbapi_conn: psycopg.Connection, _record: object) -> None:
            dbapi_conn.adapters.register_loader("jsonb", TextLoader)
            dbapi_conn.adapters.register_loader("json", TextLoader)

    #: The signature of `amrorch_append` (migration 0006), as `to_regprocedure` takes it.
    APPEND_FUNCTION = (
        "amrorch_append(text, bigint, text, text[], bigint[], integer[], integer[], text[], integer[], text[], "
        "text[], double precision[], boolean[], double precision, text)"
    )
    _APPEND_SQL = (
        "SELECT outcome, stream, num, txt FROM amrorch_append(%s::text, %s::bigint, %s::text, %b::text[], "
        "%b::bigint[], %b::int[], %b::int[], %b::text[], %b::int[], %b::text[], %b::text[], %b::float8[], "
        f"%b::boolean[], %s::float8, '{NOTIFY_CHANNEL}')"
    )
    # The same call for one event of one stream, its arrays built on the server: psycopg dumps a list
    # parameter in Python (its element type looked up, then each element), eleven of them a call.
    _APPEND_ONE_SQL = (
        "SELECT outcome, stream, num, txt FROM amrorch_append(%s::text, %s::bigint, %s::text, ARRAY[%s::text], "
        "ARRAY[%s::bigint], '{1}'::int[], '{1}'::int[], ARRAY[%s::text], ARRAY[%s::int], ARRAY[%s::text], "
        f"ARRAY[%s::text], ARRAY[%s::float8], ARRAY[%s::boolean], %s::float8, '{NOTIFY_CHANNEL}')"
    )

    def adapt_to_schema(self, engine: sa.Engine) -> None:
        """One append, one statement, where the schema has `amrorch_append` (a log opened without upgrading
        may be older): it checks and writes under the write lock as the store's statements would."""
        with engine.connect() as connection:
            found = connection.execute(sa.text("SELECT to_regprocedure(:f) IS NOT NULL"), {"f": self.APPEND_FUNCTION})
            found_it = bool(found.scalar())
            self.append_call_sql = self._APPEND_SQL if found_it else None
            self.append_one_call_sql = self._APPEND_ONE_SQL if found_it else None

    def begin_write(self, cursor: Any) -> None:
        # psycopg opens the transaction implicitly with the first statement.
        cursor.execute("SELECT pg_advisory_xact_lock(%s)", (WRITE_LOCK_KEY,))

    def after_append(self, cursor: Any, last_position: int) -> None:
        cursor.execute("SELECT pg_notify(%s, %s)", (NOTIFY_CHANNEL, str(last_position)))

    def commit(self, connection: Any, cursor: Any) -> None:
        connection.commit()

    def rollback(self, connection: Any, cursor: Any) -> None:
        connection.rollback()

    def is_broken(self, connection: Any) -> bool:
        return bool(connection.closed or connection.broken)

    def idle_connection_lost(self, connection: Any) -> bool:
        # An idle connection gets nothing from the server unasked (it LISTENs to nothing): a readable
        # socket is a terminated backend's FATAL message or a closed one. Anything else readable, e.g. a
        # NOTICE, only costs a checkout of another connection.
        if connection.closed or connection.broken:
            return True
        if connection.info.transaction_status != psycopg.pq.TransactionStatus.IDLE:
            return True
        poll = select.poll()
        poll.register(connection.fileno(), select.POLLIN | select.POLLERR | select.POLLHUP)
        return bool(poll.poll(0))

    def _listener(self) -> tuple[psycopg.Connection, bool]:
        listener = getattr(self._local, "conn", None)
        if listener is not None and not listener.closed:
            return listener, False
        listener = psycopg.connect(self._conninfo, autocommit=True)
        listener.execute(f"LISTEN {NOTIFY_CHANNEL}")
        self._local.conn = listener
        with self._lock:
            self._listeners.append(listener)
        return listener, True

    def wait_for_events(self, store: SqlEventStore, after_position: int, timeout: float) -> None:
        try:
            listener, fresh = self._listener()
        except psycopg.Error:
            # No LISTEN connection: fall back to one poll interval.
            threading.Event().wait(min(timeout, 0.2))
            return
        if fresh and store.last_position() > after_position:
            return  # an append committed before LISTEN took effect
        try:
            for _ in listener.notifies(timeout=timeout, stop_after=1):
                break
        except psycopg.Error:
            listener.close()

    def presence(self, holder: str) -> SessionPresence:
        return SessionPresence(self._conninfo, holder)

    def close(self) -> None:
        with self._lock:
            for listener in self._listeners:
                with contextlib.suppress(Exception):
                    listener.close()
            self._listeners.clear()
