"""Presence on PostgreSQL: a holder killed with SIGKILL hands its leases on long before their TTL,
a live holder whose connection was dropped keeps them, and epochs still fence the dead one's writes."""

from __future__ import annotations

import multiprocessing
import os
import signal
import time

import pytest

from orchestrator.errors import FencingError
from orchestrator.events import WorkerHeartbeat
from orchestrator.runtime.claims import LeasedClaims
from orchestrator.store import ANY_VERSION, Fence, open_store
from orchestrator.store.leases import LeaseTable
from orchestrator.store.presence import PRESENCE_KEY
from tests.store.workers import hold_leases_forever

NAMES = ["mission:m1", "world"]


@pytest.fixture
def store(pg_url):
    with open_store(pg_url) as s:
        yield s


def _take_until(claims: LeasedClaims, names: list[str], timeout: float) -> tuple[dict, float]:
    started = time.monotonic()
    while time.monotonic() - started < timeout:
        taken = claims.take("standby", names, len(names))
        if taken:
            return taken, time.monotonic() - started
        time.sleep(0.05)
    return {}, timeout


def test_a_killed_holders_leases_are_taken_within_the_grace_not_the_ttl(store, pg_url) -> None:
    ctx = multiprocessing.get_context("spawn")
    ready = ctx.Event()
    holder = ctx.Process(target=hold_leases_forever, args=(pg_url, "doomed", NAMES, ready), daemon=True)
    holder.start()
    try:
        assert ready.wait(60)
        standby = LeasedClaims(store, ttl=60.0, grace=0.3)
        assert standby.take("standby", NAMES, 2) == {}, "a present holder keeps its unexpired leases"
        assert LeaseTable(store).presence_of_holders(NAMES, "standby") == {"doomed": True}
        os.kill(holder.pid, signal.SIGKILL)
        holder.join(10)
        taken, waited = _take_until(standby, NAMES, timeout=10.0)
        assert sorted(taken) == NAMES and waited < 3.0, (taken, waited)
        assert {n: f.epoch for n, f in taken.items()} == {"mission:m1": 2, "world": 2}
        with pytest.raises(FencingError):  # what the dead holder might still have had in flight
            store.append("mission-m1", [WorkerHeartbeat("doomed")], ANY_VERSION, fence=Fence("mission:m1", 1))
        standby.leave("standby")
    finally:
        if holder.is_alive():
            holder.kill()


def test_a_live_holder_whose_connection_was_dropped_keeps_its_leases(store) -> None:
    holder = LeasedClaims(store, ttl=60.0)
    assert sorted(holder.take("alive", NAMES, 2)) == NAMES
    assert holder._presence.wait_held(10.0)
    standby = LeasedClaims(store, ttl=60.0, grace=0.5)
    with store.engine.connect() as conn:  # what pg_terminate_backend does to a worker's presence
        conn.exec_driver_sql(
            "SELECT pg_terminate_backend(pid) FROM pg_locks WHERE locktype = 'advisory' "
            f"AND classid = {PRESENCE_KEY} AND objsubid = 2"
        )
        conn.commit()
    looks = []
    for _ in range(8):  # looks over 1.6 s: the holder is back within one reconnect interval
        looks.append(standby.take("standby", NAMES, 2))
        time.sleep(0.2)
    assert all(look == {} for look in looks), looks
    assert holder._presence.held
    assert holder.renew("alive", holder.take("alive", NAMES, 2)) == set()
    holder.leave("alive")
    taken, _ = _take_until(standby, NAMES, timeout=5.0)
    assert sorted(taken) == NAMES, "once it left, its leases go after the grace"
    standby.leave("standby")


def test_sqlite_has_no_presence_and_keeps_to_the_ttl(sqlite_url) -> None:
    with open_store(sqlite_url) as store:
        holder, standby = LeasedClaims(store, ttl=0.5), LeasedClaims(store, ttl=60.0, grace=0.0)
        assert holder.take("w1", NAMES, 2) and holder._presence is None
        assert standby.take("w2", NAMES, 2) == {}
        time.sleep(0.6)
        assert sorted(standby.take("w2", NAMES, 2)) == NAMES
