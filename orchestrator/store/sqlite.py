"""SQLite backend: WAL journal, one writer at a time (`BEGIN IMMEDIATE`), busy timeout, polling.

pysqlite's own transaction handling is switched off so that we emit BEGIN
ourselves: IMMEDIATE for appends (the write lock is taken before reading the
current version, so the check and the insert are atomic), DEFERRED otherwise.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any

import sqlalchemy as sa

from orchestrator.store.dialect import Dialect

if TYPE_CHECKING:
    from orchestrator.store.sql import SqlEventStore

SYNCHRONOUS_MODES = ("OFF", "NORMAL", "FULL", "EXTRA")


class SqliteDialect(Dialect):
    name = "sqlite"
    placeholder = "?"
    json_placeholder = "?"
    now_sql = "((julianday('now') - 2440587.5) * 86400.0)"
    single_writer = True

    def __init__(self, poll_interval: float = 0.05) -> None:
        self.poll_interval = poll_interval

    @staticmethod
    def configure(engine: sa.Engine, synchronous: str, busy_timeout_ms: int) -> None:
        """Install the pragmas and the BEGIN handling on every new connection."""
        synchronous = synchronous.upper()
        if synchronous not in SYNCHRONOUS_MODES:
            raise ValueError(f"synchronous must be one of {', '.join(SYNCHRONOUS_MODES)}")

        @sa.event.listens_for(engine, "connect")
        def _on_connect(dbapi_conn, _record):
            dbapi_conn.isolation_level = None
            cursor = dbapi_conn.cursor()
            cursor.execute(f"PRAGMA busy_timeout = {int(busy_timeout_ms)}")
            cursor.execute("PRAGMA journal_mode = WAL")
            cursor.execute(f"PRAGMA synchronous = {synchronous}")
            cursor.execute("PRAGMA foreign_keys = ON")
            cursor.execute("PRAGMA cache_size = -65536")
            cursor.execute("PRAGMA temp_store = MEMORY")
            cursor.close()

        @sa.event.listens_for(engine, "begin")
        def _on_begin(conn: sa.Connection) -> None:
            conn.exec_driver_sql("BEGIN")

    def begin_write(self, cursor: Any) -> None:
        cursor.execute("BEGIN IMMEDIATE")

    def begin_lease(self, cursor: Any) -> None:
        cursor.execute("BEGIN IMMEDIATE")

    def commit(self, connection: Any, cursor: Any) -> None:
        cursor.execute("COMMIT")

    def rollback(self, connection: Any, cursor: Any) -> None:
        if connection.in_transaction:
            cursor.execute("ROLLBACK")

    def wait_for_events(self, store: SqlEventStore, after_position: int, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while store.last_position() <= after_position:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return
            time.sleep(min(self.poll_interval, remaining))
