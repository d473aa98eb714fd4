"""The durable event log. `open_store(url)` picks the backend from the URL.

What callers use: `EventStore` (append, append_batch, read_all, read_stream, subscribe, ...),
`open_store`, the envelope types, and `retry_unavailable` (`retry.py`) around operations that
are safe to repeat. Leases are `store.leases`.
"""

from __future__ import annotations

import os
import sqlite3
from pathlib import Path

import sqlalchemy as sa

from orchestrator.errors import ConfigurationError, StoreUnavailable
from orchestrator.store.base import (
    ANY_VERSION,
    NO_STREAM,
    EventStore,
    Fence,
    NewEvent,
    RecordedEvent,
    StoreStats,
    StreamAppend,
)
from orchestrator.store.dialect import Dialect
from orchestrator.store.faults import is_infrastructure_error, reason
from orchestrator.store.retry import RETRIES, Backoff, retry_unavailable

DEFAULT_DATABASE_URL = "sqlite:///./amrorch.db"

__all__ = [
    "ANY_VERSION",
    "DEFAULT_DATABASE_URL",
    "NO_STREAM",
    "RETRIES",
    "Backoff",
    "EventStore",
    "Fence",
    "NewEvent",
    "RecordedEvent",
    "StoreStats",
    "StreamAppend",
    "display_url",
    "open_store",
    "resolve_database_url",
    "retry_unavailable",
]


def resolve_database_url(cli_value: str | None = None) -> str:
    """`--db`, else `AMRORCH_DATABASE_URL`, else `sqlite:///./amrorch.db`."""
    return cli_value or os.environ.get("AMRORCH_DATABASE_URL") or DEFAULT_DATABASE_URL


def display_url(url: str | sa.URL) -> str:
    """The URL with any password masked, for messages and logs."""
    try:
        return sa.make_url(url).render_as_string(hide_password=True)
    except Exception:
        text = str(url)
        return text.split("@", 1)[-1] if "@" in text else text


def _parse_url(url: str) -> sa.URL:
    try:
        parsed = sa.make_url(url)
    except sa.exc.ArgumentError as exc:
        raise ConfigurationError(f"invalid database URL {display_url(url)!r}: {exc}") from None
    if parsed.get_backend_name() == "postgresql" and parsed.get_driver_name() != "psycopg":
        parsed = parsed.set(drivername="postgresql+psycopg")
    return parsed


def open_store(
    url: str | None = None,
    *,
    upgrade: bool = True,
    sqlite_synchronous: str | None = None,
    busy_timeout_ms: int = 30_000,
    pool_size: int = 5,
    existing: bool = False,
) -> EventStore:
    """Open the event store at `url`, migrating the schema to head unless `upgrade=False`.

    SQLite URLs may carry `?synchronous=FULL|NORMAL` (default NORMAL, or the
    AMRORCH_SQLITE_SYNCHRONOUS variable). Raises StoreUnavailable naming the URL
    (without password) when the database cannot be reached, ConfigurationError when a
    SQLite file is not a database, or (with `existing`, for commands that only read a
    log) does not exist: a mistyped path is then an error, not a new empty log.
    """
    from orchestrator.store.sql import SqlEventStore

    raw_url = resolve_database_url(url)
    parsed = _parse_url(raw_url)
    shown = display_url(parsed)
    backend = parsed.get_backend_name()
    if backend == "sqlite":
        from orchestrator.store.sqlite import SqliteDialect

        query = dict(parsed.query)
        synchronous = (
            sqlite_synchronous
            or query.pop("synchronous", None)
            or os.environ.get("AMRORCH_SQLITE_SYNCHRONOUS")
            or "NORMAL"
        )
        parsed = parsed.set(query=query)
        if parsed.database in (None, "", ":memory:"):
            raise ConfigurationError(f"{shown}: the event store needs a file database (e.g. sqlite:///./amrorch.db)")
        if existing and not Path(parsed.database).is_file():
            raise ConfigurationError(f"{shown}: no such database file (`amrorch db upgrade --db URL` creates one)")
        engine = sa.create_engine(parsed, connect_args={"timeout": busy_timeout_ms / 1000, "check_same_thread": False})
        try:
            SqliteDialect.configure(engine, str(synchronous), busy_timeout_ms)
        except ValueError as exc:
            raise ConfigurationError(f"{shown}: {exc}") from None
        dialect: Dialect = SqliteDialect()
    elif backend == "postgresql":
        from orchestrator.store.postgres import PostgresDialect

        # pre-ping: a pooled connection the server dropped (restart, pg_terminate_backend,
        # idle timeout) is found at checkout and replaced, instead of failing the next append.
        engine = sa.create_engine(
            parsed,
            pool_size=pool_size,
            pool_pre_ping=True,
            connect_args={"connect_timeout": 5},
        )
        PostgresDialect.configure(engine)
        conninfo = parsed.set(drivername="postgresql").render_as_string(hide_password=False)
        dialect = PostgresDialect(conninfo)
    else:
        raise ConfigurationError(f"unsupported database {shown!r}: use sqlite:///PATH or postgresql://...")
    stage = "cannot connect to"
    try:
        with engine.connect() as conn:
            conn.execute(sa.text("SELECT 1"))
        if upgrade:
            from orchestrator.store.migrate import upgrade_schema

            stage = "lost the connection to"
            upgrade_schema(engine)
        dialect.adapt_to_schema(engine)
    except Exception as exc:
        # Unreachable, or lost while migrating: one line naming the URL, never a traceback.
        engine.dispose()
        if is_infrastructure_error(exc):
            doing = "" if stage == "cannot connect to" else " while upgrading its schema"
            raise StoreUnavailable(f"{stage} {shown}{doing}: {reason(exc)}", exc) from None
        if backend == "sqlite" and type(getattr(exc, "orig", None)) is sqlite3.DatabaseError:
            raise ConfigurationError(f"{shown}: {reason(exc)}") from None  # "file is not a database"
        raise
    return SqlEventStore(engine, dialect, shown)
