"""The retry helper and the error classification, on plain functions and on a real SQLite lock."""

from __future__ import annotations

import sqlite3
import threading

import psycopg
import pytest
import sqlalchemy as sa

from orchestrator.errors import ConcurrencyError, FencingError, StoreUnavailable
from orchestrator.store import NO_STREAM, Backoff, open_store, retry_unavailable
from orchestrator.store.faults import is_infrastructure_error, translate
from orchestrator.store.retry import RetryCounter
from tests.store.contract import ping


def _failing(times: int, error: BaseException):
    calls = []

    def operation():
        calls.append(1)
        if len(calls) <= times:
            raise error
        return len(calls)

    return operation, calls


def test_retries_store_unavailable_with_seeded_growing_waits_and_counts_them() -> None:
    waits: list[float] = []
    counter = RetryCounter()
    operation, _calls = _failing(3, StoreUnavailable("db away"))
    backoff = Backoff(attempts=5, initial=0.1, maximum=0.3, multiplier=2.0, jitter=0.5, seed=7)
    assert retry_unavailable(operation, what="append", backoff=backoff, sleep=waits.append, counter=counter) == 4
    assert waits == backoff.delays()[:3]
    # 0.1 doubling to at most 0.3, each shortened by up to half of itself
    for wait, nominal in zip(backoff.delays(), [0.1, 0.2, 0.3, 0.3]):
        assert nominal / 2 <= wait <= nominal
    assert len(set(backoff.delays())) == 4  # jittered, not a fixed ladder
    assert backoff.delays() == Backoff(attempts=5, initial=0.1, maximum=0.3, seed=7).delays()  # same seed, same waits
    assert counter.snapshot() == ({"append": 3}, {})


def test_gives_up_after_the_last_attempt_with_the_last_error() -> None:
    counter = RetryCounter()
    operation, calls = _failing(10, StoreUnavailable("still away"))
    with pytest.raises(StoreUnavailable, match="still away"):
        retry_unavailable(operation, what="read", backoff=Backoff(attempts=3), sleep=lambda _: None, counter=counter)
    assert len(calls) == 3 and counter.snapshot() == ({"read": 2}, {"read": 1})


@pytest.mark.parametrize("error", [ConcurrencyError("s", 1, 2), FencingError("stale"), ValueError("bug")])
def test_other_errors_are_not_retried(error) -> None:
    operation, calls = _failing(1, error)
    with pytest.raises(type(error)):
        retry_unavailable(operation, what="append", sleep=lambda _: None, counter=RetryCounter())
    assert len(calls) == 1


def test_a_set_stop_event_ends_the_waiting() -> None:
    stop = threading.Event()
    stop.set()
    operation, calls = _failing(10, StoreUnavailable("away"))
    with pytest.raises(StoreUnavailable):
        retry_unavailable(operation, what="append", stop=stop, counter=RetryCounter())
    assert len(calls) == 1


def test_backoff_rejects_nonsense() -> None:
    with pytest.raises(ValueError, match="attempts"):
        Backoff(attempts=0)
    with pytest.raises(ValueError):
        Backoff(initial=5, maximum=1)
    assert Backoff(attempts=4, initial=1, maximum=3, multiplier=2).budget == 1 + 2 + 3


@pytest.mark.parametrize(
    ("error", "infrastructure"),
    [
        (psycopg.OperationalError("server closed the connection unexpectedly"), True),
        (psycopg.errors.AdminShutdown("terminating connection due to administrator command"), True),
        (psycopg.errors.SerializationFailure("could not serialize access"), True),
        (psycopg.errors.DeadlockDetected("deadlock detected"), True),
        (psycopg.InterfaceError("the connection is closed"), True),
        (psycopg.errors.UniqueViolation("duplicate key"), False),
        (psycopg.errors.UndefinedTable("relation does not exist"), False),
        (sqlite3.OperationalError("database is locked"), True),
        (sqlite3.OperationalError("disk I/O error"), True),
        (sqlite3.OperationalError("no such table: events"), False),
        (sqlite3.IntegrityError("UNIQUE constraint failed"), False),
        (sa.exc.OperationalError("SELECT 1", {}, psycopg.OperationalError("connection refused")), True),
        (sa.exc.ProgrammingError("SELECT x", {}, psycopg.errors.SyntaxError("syntax error")), False),
        (sa.exc.TimeoutError("QueuePool limit reached"), True),
        (ConcurrencyError("s", 1, 2), False),
        (ValueError("bug"), False),
    ],
)
def test_classification(error, infrastructure) -> None:
    assert is_infrastructure_error(error) is infrastructure
    translated = translate(error, "postgresql+psycopg://u@h/db", "append to 'mission-a'")
    if infrastructure:
        assert isinstance(translated, StoreUnavailable) and translated.original is error
        assert str(translated).startswith("postgresql+psycopg://u@h/db: append to 'mission-a' failed")
        assert "\n" not in str(translated)
    else:
        assert translated is error


def test_sqlite_locked_past_the_busy_timeout_is_unavailable_and_retryable(sqlite_url) -> None:
    """A writer that holds SQLite's lock longer than the busy timeout: StoreUnavailable, then a retry succeeds."""
    with open_store(sqlite_url, busy_timeout_ms=100) as store:
        holder = sqlite3.connect(sa.make_url(sqlite_url).database, isolation_level=None, check_same_thread=False)
        holder.execute("BEGIN IMMEDIATE")
        try:
            with pytest.raises(StoreUnavailable, match="database is locked") as caught:
                store.append("mission-a", [ping(1)], NO_STREAM, command_id="c1")
            assert isinstance(caught.value.original, sqlite3.OperationalError)
            threading.Timer(0.3, lambda: holder.execute("COMMIT")).start()
            positions = retry_unavailable(
                lambda: store.append("mission-a", [ping(1)], NO_STREAM, command_id="c1"),
                what="append",
                backoff=Backoff(attempts=20, initial=0.05, maximum=0.2),
                counter=RetryCounter(),
            )
        finally:
            holder.close()
        assert positions == [1] and store.last_position() == 1
