"""SQLite backend: WAL journal, one writer at a time (`BEGIN IMMEDIATE`), busy timeout, polling.

pysqlite's own transaction handling is switched off so that we emit BEGIN
ourselves: IMMEDIATE for appends (the write lock is taken before reading the
current version, so the check and the insert are atomic), DEFERRED for reads.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Iterator
from typing import TYPE_CHECKING

import sqlalchemy as sa

from orchestrator.store.dialect import Dialect

if TYPE_CHECKING:
    from orchestrator.store.sql import SqlEventStore

SYNCHRONOUS_MODES = ("OFF", "NORMAL", "FULL", "EXTRA")
_WRITE_FLAG = "amrorch_write"


class SqliteDialect(Dialect):
    name = "sqlite"

    def __init__(self, poll_interval: float = 0.05) -> None:
        self.poll_interval = poll_interval

    @staticmethod
    def configure(engine: sa.Engine, synchronous: str, busy_timeout_ms: int) -> None:
        """Install the pragmas and the BEGIN handling on every new connection."""
        synchronous = synchronous.upper()
        if synchronous not in SYNCHRONOUS_MODES:
            raise ValueError(f"synchronous must be one of {', '.join(SYNCHRONOUS_MODES)}")

        @sa.event.listens_for(engine, "connect")
        def _on_connect(dbapi_conn, _record):  # noqa: ANN001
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
            immediate = conn.info.pop(_WRITE_FLAG, False)
            conn.exec_driver_sql("BEGIN IMMEDIATE" if immediate else "BEGIN")

    @contextlib.contextmanager
    def write_transaction(self, engine: sa.Engine) -> Iterator[sa.Connection]:
        with engine.connect() as conn:
            conn.info[_WRITE_FLAG] = True
            with conn.begin():
                yield conn

    def wait_for_events(self, store: SqlEventStore, after_position: int, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while store.last_position() <= after_position:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return
            time.sleep(min(self.poll_interval, remaining))
