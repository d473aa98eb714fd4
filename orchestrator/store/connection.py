"""One unit of work on a pooled raw DBAPI connection, with the pool kept healthy when it fails.

The store's hot paths (appends, reads, leases) skip SQLAlchemy's Connection and run on the
driver's cursor of a connection checked out of the engine's pool, or of one kept checked out
for a store's appends (`HeldConnection`). This module is the only place that does so. On
failure the original error is what the caller sees, never a failed rollback's; a connection
that failed because the database went away (or whose rollback failed) is invalidated, so the
pool never hands it out again; and infrastructure errors become StoreUnavailable
(`faults.py`). It knows nothing of events or leases.
"""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Callable, Iterator
from typing import Any, TypeVar

import sqlalchemy as sa

from orchestrator.log import get_logger
from orchestrator.store.dialect import Dialect
from orchestrator.store.faults import is_infrastructure_error, unavailable

T = TypeVar("T")


def _log():  # looked up per use: a failed rollback is rare, and the configuration may change meanwhile
    return get_logger("store.connection")


def _checkout(engine: sa.Engine, url: str, doing: str) -> Any:
    try:
        return engine.raw_connection()
    except Exception as exc:
        if is_infrastructure_error(exc):
            raise unavailable(exc, url, doing) from exc
        raise


def _cursor(raw: Any, url: str, doing: str) -> Any:
    try:
        return raw.cursor()
    except Exception as exc:
        if is_infrastructure_error(exc):
            raw.invalidate(exc)
            raise unavailable(exc, url, doing) from exc
        raise


def _discard_if_broken(engine: sa.Engine, raw: Any, dialect: Dialect, exc: BaseException, cursor: Any) -> None:
    """Invalidate `raw` when the error says its connection is gone, so it is not pooled again."""
    dbapi = raw.dbapi_connection
    broken = dbapi is None or dialect.is_broken(raw.driver_connection)
    if not broken and isinstance(exc, Exception):
        try:
            broken = engine.dialect.is_disconnect(exc, dbapi, cursor)  # type: ignore[arg-type]
        except Exception:
            broken = True
    if broken:
        raw.invalidate(exc if isinstance(exc, Exception) else None)


class HeldConnection:
    """One connection of the pool kept checked out for a store's appends, lent to one unit of work at a
    time, so that no append pays the pool's checkout and check-in (a fifth of a single-event append's CPU
    on SQLite) or, on PostgreSQL, its pre-ping round trip (a fifth of an append's wall time). Where the
    database lets one writer in at a time anyway (SQLite's file lock, PostgreSQL's write lock), a
    process's appending threads queue on this lock instead of in the database, each woken as soon as it
    is free. With `autocommit` the connection stays in autocommit while held (an append that is one
    statement) and leaves it before it goes back to the pool.

    Instead of a ping, a lend asks the dialect whether the idle connection was lost
    (`Dialect.idle_connection_lost`: a terminated backend or a restarted server leaves its socket
    readable) and checks out another if so. After any failure the connection goes back to the pool
    (invalidated where it is broken) and the next unit of work checks out another; `close` gives it back.
    """

    def __init__(self, engine: sa.Engine, dialect: Dialect, *, autocommit: bool = False) -> None:
        self._engine = engine
        self._dialect = dialect
        self._autocommit = autocommit
        self._lock = threading.Lock()
        self._raw: Any = None

    @property
    def autocommit(self) -> bool:
        return self._autocommit

    @contextlib.contextmanager
    def lent(self, url: str, doing: str) -> Iterator[Any]:
        with self._lock:
            raw = self._raw
            if raw is not None and self._dialect.idle_connection_lost(raw.driver_connection):
                self._raw = None
                raw.invalidate()
                raw.close()
                raw = None
            if raw is None:
                raw = self._raw = self._checkout(url, doing)
            try:
                yield raw
            except BaseException:
                self._raw = None
                self._give_back(raw)
                raise

    def _checkout(self, url: str, doing: str) -> Any:
        raw = _checkout(self._engine, url, doing)
        if not self._autocommit:
            return raw
        try:
            raw.driver_connection.autocommit = True
        except BaseException as exc:
            raw.invalidate()  # its state is unknown: never pool it again
            raw.close()
            if is_infrastructure_error(exc):
                raise unavailable(exc, url, doing) from exc
            raise
        return raw

    def _give_back(self, raw: Any) -> None:
        if self._autocommit and raw.dbapi_connection is not None:
            try:
                raw.driver_connection.autocommit = False
            except Exception:
                # Still in autocommit (a transaction left open, or the connection is gone): it must never be
                # pooled again, where a lease's transaction on it would commit statement by statement.
                raw.invalidate()
        raw.close()

    def close(self) -> None:
        with self._lock:
            raw, self._raw = self._raw, None
            if raw is not None:
                self._give_back(raw)


@contextlib.contextmanager
def _pooled(engine: sa.Engine, url: str, doing: str) -> Iterator[Any]:
    raw = _checkout(engine, url, doing)
    try:
        yield raw
    finally:
        raw.close()


def in_transaction(
    engine: sa.Engine,
    dialect: Dialect,
    begin: Callable[[Any], None],
    work: Callable[[Any], T],
    *,
    url: str,
    doing: str,
    held: HeldConnection | None = None,
) -> T:
    """`work(cursor)` between `begin(cursor)` and the dialect's commit; rolled back on any error. On the
    `held` connection when given, else on one checked out of the pool.

    `doing` names the operation in a StoreUnavailable message ("append to 'mission-m1'").
    """
    assert held is None or not held.autocommit, "in_transaction needs a connection held out of autocommit"
    with _pooled(engine, url, doing) if held is None else held.lent(url, doing) as raw:
        cursor = _cursor(raw, url, doing)
        try:
            begin(cursor)
            result = work(cursor)
            dialect.commit(raw.driver_connection, cursor)
            return result
        except BaseException as exc:
            infrastructure = is_infrastructure_error(exc)
            if not _rollback_quietly(raw, dialect, cursor):
                raw.invalidate()  # its state is unknown: never pool it again
            elif infrastructure:
                _discard_if_broken(engine, raw, dialect, exc, cursor)
            if infrastructure:
                raise unavailable(exc, url, doing) from exc
            raise
        finally:
            _close_quietly(cursor)


def reading(engine: sa.Engine, dialect: Dialect, work: Callable[[Any], T], *, url: str, doing: str) -> T:
    """`work(cursor)` on a pooled connection, outside any explicit transaction (the pool's
    reset on return ends the driver's implicit one)."""
    with _pooled(engine, url, doing) as raw:
        return _on_cursor(engine, dialect, raw, work, url, doing)


def as_one_transaction(
    engine: sa.Engine,
    dialect: Dialect,
    work: Callable[[Any], T],
    *,
    url: str,
    doing: str,
    held: HeldConnection,
) -> T:
    """`work(cursor)` on the `held` connection, which is held in autocommit: each statement is its own
    transaction. For work that is one statement doing all it does (PostgreSQL's `amrorch_append`), it
    saves the round trips of BEGIN and COMMIT."""
    assert held.autocommit, "as_one_transaction needs a connection held in autocommit"
    with held.lent(url, doing) as raw:
        return _on_cursor(engine, dialect, raw, work, url, doing)


def _on_cursor(engine: sa.Engine, dialect: Dialect, raw: Any, work: Callable[[Any], T], url: str, doing: str) -> T:
    """`work` on a cursor of `raw` with no transaction of its own; an infrastructure error is StoreUnavailable."""
    cursor = _cursor(raw, url, doing)
    try:
        return work(cursor)
    except BaseException as exc:
        if is_infrastructure_error(exc):
            _discard_if_broken(engine, raw, dialect, exc, cursor)
            raise unavailable(exc, url, doing) from exc
        raise
    finally:
        _close_quietly(cursor)


def _rollback_quietly(raw: Any, dialect: Dialect, cursor: Any) -> bool:
    """Roll back; False (and a debug line) when that fails too -- the caller raises the first error."""
    try:
        dialect.rollback(raw.driver_connection, cursor)
        return True
    except Exception as exc:
        _log().debug("store.rollback_failed", error=str(exc).strip().splitlines()[0] if str(exc).strip() else repr(exc))
        return False


def _close_quietly(cursor: Any) -> None:
    try:
        cursor.close()
    except Exception:
        pass  # a cursor of a lost connection; the connection itself is invalidated or closed


__all__ = ["HeldConnection", "as_one_transaction", "in_transaction", "reading"]
