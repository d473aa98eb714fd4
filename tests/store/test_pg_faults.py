"""Dropped connections on the real PostgreSQL: the store re-connects, retried appends write once.

Backends are terminated with `pg_terminate_backend` from an admin connection while the store
works. The shared server is never restarted here (see test_pg_restart.py for a private one).
"""

from __future__ import annotations

import random
import threading
import time

import psycopg
import pytest
import sqlalchemy as sa

from orchestrator.errors import StoreUnavailable
from orchestrator.store import NO_STREAM, Backoff, open_store, retry_unavailable
from orchestrator.store.leases import LeaseTable
from orchestrator.store.live import LiveTable
from orchestrator.store.postgres import WRITE_LOCK_KEY
from orchestrator.store.retry import RetryCounter
from tests.store.contract import ping


def _admin(url: str) -> psycopg.Connection:
    conninfo = sa.make_url(url).set(drivername="postgresql").render_as_string(hide_password=False)
    return psycopg.connect(conninfo, autocommit=True)


def _terminate_others(admin: psycopg.Connection) -> int:
    """Terminate every other backend of this database, waiting until each has gone; how many."""
    rows = admin.execute(
        "SELECT pg_terminate_backend(pid, 5000) FROM pg_stat_activity "
        "WHERE datname = current_database() AND pid <> pg_backend_pid() AND backend_type = 'client backend'"
    ).fetchall()
    return len(rows)


def _invalidations(store) -> list[BaseException | None]:
    seen: list[BaseException | None] = []
    sa.event.listen(store.engine.pool, "invalidate", lambda _conn, _rec, exc: seen.append(exc))
    return seen


def test_connections_the_server_dropped_are_replaced(pg_url) -> None:
    with open_store(pg_url) as store, _admin(pg_url) as admin:
        store.append("mission-a", [ping(1)], NO_STREAM)
        for round_ in range(3):
            assert _terminate_others(admin) >= 1
            # the store's held append connection is found lost before it is used (pooled ones by the pool's
            # pre-ping), and another is checked out
            assert store.append("mission-a", [ping(2 + round_)], 1 + round_) == [2 + round_]
            assert store.last_position() == 2 + round_
            assert len(store.read_all()) == 2 + round_


def test_a_connection_lost_mid_append_is_unavailable_names_its_cause_and_is_never_pooled_again(pg_url) -> None:
    with open_store(pg_url) as store, _admin(pg_url) as admin:
        invalidated = _invalidations(store)
        store.append("mission-a", [ping(1)], NO_STREAM)
        admin.execute("SELECT pg_advisory_lock(%s)", (WRITE_LOCK_KEY,))  # the append will wait for it
        error = _cut_off_while_waiting(
            admin,
            lambda: store.append("mission-a", [ping(2)], 1),
            "wait_event_type = 'Lock' AND wait_event = 'advisory'",
            "the append",
        )
        admin.execute("SELECT pg_advisory_unlock(%s)", (WRITE_LOCK_KEY,))
        assert isinstance(error, StoreUnavailable)
        assert isinstance(error.original, psycopg.OperationalError)  # the append's error, not the rollback's
        assert "terminating connection due to administrator command" in str(error)
        assert str(error).startswith(store.url_for_display) and "append to 'mission-a'" in str(error)
        assert len(invalidated) >= 1
        assert store.last_position() == 1  # nothing half-written
        for i in range(10):  # more appends than the pool holds: none gets the dead connection
            store.append("mission-a", [ping(3 + i)], 1 + i)
        assert store.last_position() == 11


def test_live_state_read_cut_off_is_unavailable_and_the_next_read_reconnects(pg_url) -> None:
    # The world's clock row is read by every worker each step: a dropped connection there is an outage to
    # ride out (StoreUnavailable), not a worker's crash.
    with open_store(pg_url) as store, _admin(pg_url) as admin:
        live = LiveTable(store)
        live.put("world", 1, 5.0, {"robots": {}})
        admin.execute("BEGIN")
        admin.execute("LOCK TABLE live_state IN ACCESS EXCLUSIVE MODE")  # the read will wait for it
        error = _cut_off_while_waiting(admin, lambda: live.get("world"), "wait_event_type = 'Lock'", "the read")
        admin.execute("COMMIT")
        assert isinstance(error, StoreUnavailable), error
        assert "read live state 'world'" in str(error)
        assert live.get("world").sim_time == 5.0


def _cut_off_while_waiting(admin: psycopg.Connection, call, waiting_on: str, what: str):
    """Run `call` in a thread, terminate its backend once pg_stat_activity shows it waiting
    (`waiting_on`: a condition on that view), and return what it returned or raised."""
    outcome: list = []
    worker = threading.Thread(target=lambda: outcome.append(_capture(call)))
    worker.start()
    deadline = time.monotonic() + 20
    waiting: list = []
    while not waiting and time.monotonic() < deadline:
        waiting = admin.execute(
            f"SELECT pid FROM pg_stat_activity WHERE datname = current_database() AND pid <> pg_backend_pid() "
            f"AND {waiting_on}"
        ).fetchall()
        time.sleep(0.02)
    assert waiting, f"{what} never waited"
    admin.execute("SELECT pg_terminate_backend(%s)", waiting[0])
    worker.join(20)
    (result,) = outcome
    return result


def _capture(fn):
    try:
        return fn()
    except BaseException as exc:
        return exc


def test_retried_appends_with_command_ids_write_once_while_backends_are_terminated(pg_url) -> None:
    """A writer appends 2-stream batches under command ids through retry_unavailable while a killer
    terminates its backends at seeded random moments; every batch lands exactly once."""
    batches, size = 150, 3
    counter = RetryCounter()
    with open_store(pg_url) as store, _admin(pg_url) as admin:
        done = threading.Event()
        kills = []

        def killer() -> None:
            rng = random.Random(15)
            while not done.is_set() and len(kills) < 25:
                time.sleep(rng.uniform(0.01, 0.08))
                kills.append(_terminate_others(admin))

        thread = threading.Thread(target=killer)
        thread.start()
        written = 0
        try:
            # At least `batches`, and on until the killer has hit a few backends and an append was
            # retried (a fast machine writes 150 batches before the killer has woken five times).
            while written < batches or ((sum(kills) <= 5 or counter.total == 0) and written < 40 * batches):
                n = written
                items = [
                    (f"mission-m{n % 5}", -1, [ping(n * 10 + i) for i in range(size)]),
                    ("robot-r1", -1, [ping(n * 10 + 9)]),
                ]
                retry_unavailable(
                    lambda items=items, n=n: store.append_batch(items, command_id=f"tick-{n}"),
                    what="append_batch",
                    backoff=Backoff(attempts=30, initial=0.01, maximum=0.2),
                    counter=counter,
                )
                written += 1
        finally:
            done.set()
            thread.join(30)
        assert sum(kills) > 5, "the killer never hit a backend"
        assert counter.total > 0, "no append was ever retried: the test did not exercise a lost connection"
        records = store.read_all(decode=False)
        assert [r.position for r in records] == list(range(1, len(records) + 1))
        by_command: dict[str, int] = {}
        for r in records:
            by_command[r.command_id] = by_command.get(r.command_id, 0) + 1
        assert by_command == {f"tick-{n}": size + 1 for n in range(written)}
        for stream in store.stream_ids():
            versions = [r.stream_version for r in store.read_stream(stream, decode=False)]
            assert versions == list(range(1, len(versions) + 1))


def test_lease_renewal_survives_a_dropped_connection(pg_url) -> None:
    with open_store(pg_url) as store, _admin(pg_url) as admin:
        leases = LeaseTable(store)
        got = leases.acquire("w1", [f"mission:m{i}" for i in range(20)], ttl=30)
        held = {a.lease.name: a.lease.epoch for a in got}
        _terminate_others(admin)
        assert leases.renew("w1", held, ttl=30) == set()
        leases.release("w1", {"mission:m3": held["mission:m3"]})
        [taken] = leases.acquire("w2", ["mission:m3"], ttl=30)
        assert leases.renew("w1", held, ttl=30) == {"mission:m3"}, "the renewal names exactly the lease it lost"
        assert taken.lease.epoch == held["mission:m3"] + 1


def test_open_store_losing_its_connection_while_migrating_is_one_line(pg_url) -> None:
    from orchestrator.store.migrate import _MIGRATION_LOCK_KEY

    with _admin(pg_url) as admin:
        admin.execute("SELECT pg_advisory_lock(%s)", (_MIGRATION_LOCK_KEY,))  # another worker migrating
        error = _cut_off_while_waiting(admin, lambda: open_store(pg_url), "wait_event = 'advisory'", "open_store")
    assert isinstance(error, StoreUnavailable), error
    shown = sa.make_url(pg_url).render_as_string(hide_password=True)
    assert str(error).startswith(f"lost the connection to {shown} while upgrading its schema: terminating connection")
    assert "\n" not in str(error)


def test_an_unreachable_server_is_one_line_naming_the_url() -> None:
    with pytest.raises(StoreUnavailable) as caught:
        open_store("postgresql://nobody:secret@127.0.0.1:1/none")
    text = str(caught.value)
    assert text.startswith("cannot connect to postgresql://nobody:***@127.0.0.1:1/none: ")
    assert "secret" not in text and "\n" not in text
