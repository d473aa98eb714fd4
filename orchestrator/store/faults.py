"""Database errors at the store boundary: which are the infrastructure's, and what a caller is told.

One classification for every backend. Infrastructure errors -- a connection refused or lost, a
server restarting or shut down by an administrator, a serialization failure or deadlock, SQLite's
"database is locked" past the busy timeout, a pool that has no connection to give -- pass, so they
become `StoreUnavailable` (retryable, carrying the driver's error). Everything else keeps its
meaning: the store's own errors (ConcurrencyError, FencingError, ...) are raised as they are, and a
programming or data error stays the driver's exception. It decides nothing about retrying; that is
`retry.py`.
"""

from __future__ import annotations

import sqlite3

import psycopg
import sqlalchemy as sa

from orchestrator.errors import OrchestratorError, StoreUnavailable

#: SQLite's OperationalError covers passing conditions and mistakes alike; these words are the former.
_SQLITE_PASSING = ("database is locked", "database table is locked", "disk i/o error", "unable to open database")


def is_infrastructure_error(exc: BaseException) -> bool:
    """Whether `exc` says the database is away or refused for a passing reason (see module docstring)."""
    if isinstance(exc, StoreUnavailable):
        return True
    if isinstance(exc, OrchestratorError):
        return False
    if isinstance(exc, sa.exc.DBAPIError):
        if exc.connection_invalidated:
            return True
        if exc.orig is not None:
            return is_infrastructure_error(exc.orig)
        return isinstance(exc, sa.exc.OperationalError | sa.exc.InterfaceError)
    if isinstance(exc, sa.exc.TimeoutError | sa.exc.DisconnectionError):
        return True  # no pooled connection came free in time / a checkout found it dead
    # psycopg: class 08 (connection), 40 (serialization, deadlock), 53 (resources), 57 (shutdown,
    # cancel), 55P03 (lock not available) are OperationalError; a closed connection is InterfaceError.
    if isinstance(exc, psycopg.OperationalError | psycopg.InterfaceError):
        return True
    if isinstance(exc, sqlite3.OperationalError):
        text = str(exc).lower()
        return any(word in text for word in _SQLITE_PASSING)
    return isinstance(exc, ConnectionError | TimeoutError)


def reason(exc: BaseException) -> str:
    """The first line of the driver's message, without SQLAlchemy's decoration."""
    inner = exc.orig if isinstance(exc, sa.exc.DBAPIError) and exc.orig is not None else exc
    text = str(inner).strip()
    return text.splitlines()[0] if text else type(inner).__name__


def unavailable(exc: BaseException, url: str, doing: str) -> StoreUnavailable:
    """The StoreUnavailable for infrastructure error `exc` while `doing` something on `url`."""
    if isinstance(exc, StoreUnavailable):
        return exc
    return StoreUnavailable(f"{url}: {doing} failed, the database is unavailable: {reason(exc)}", exc)


def translate(exc: BaseException, url: str, doing: str) -> BaseException:
    """`exc` as the store raises it: StoreUnavailable for an infrastructure error, else `exc` itself."""
    return unavailable(exc, url, doing) if is_infrastructure_error(exc) else exc


__all__ = ["is_infrastructure_error", "reason", "translate", "unavailable"]
