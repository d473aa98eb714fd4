"""Leases and fencing on both dialects: acquisition, expiry, takeover with a new epoch, refused stale appends."""

from __future__ import annotations

import threading
import time

import pytest

from orchestrator.errors import FencingError
from orchestrator.events import WorkerHeartbeat
from orchestrator.store import ANY_VERSION, Fence, open_store
from orchestrator.store.leases import LeaseTable


@pytest.fixture
def store(any_url):
    with open_store(any_url) as s:
        yield s


def test_acquire_is_exclusive_until_expiry_then_moves_with_a_new_epoch(store) -> None:
    leases = LeaseTable(store)
    [first] = leases.acquire("w1", ["mission:m1"], ttl=0.5)
    assert (first.lease.holder, first.lease.epoch, first.previous_holder) == ("w1", 1, None)
    assert leases.acquire("w2", ["mission:m1"], ttl=0.5) == []
    again = leases.acquire("w1", ["mission:m1"], ttl=0.5)
    assert [a.lease.epoch for a in again] == [1], "the holder renews, the epoch stays"
    time.sleep(0.6)
    [taken] = leases.acquire("w2", ["mission:m1"], ttl=5)
    assert (taken.lease.holder, taken.lease.epoch, taken.previous_holder) == ("w2", 2, "w1")
    assert leases.renew("w1", {"mission:m1": 1}, ttl=5) == {"mission:m1"}
    assert leases.renew("w2", {"mission:m1": 2}, ttl=5) == set()


def test_release_frees_at_once_and_limit_caps_a_claim(store) -> None:
    leases = LeaseTable(store)
    got = leases.acquire("w1", ["a", "c", "b"], ttl=60, limit=2)
    assert [a.lease.name for a in got] == ["a", "b"]
    leases.release("w1", {"a": 1})
    [a] = leases.acquire("w2", ["a"], ttl=60)
    assert (a.lease.epoch, a.previous_holder) == (2, None)
    assert [(x.name, x.holder) for x in leases.leases()] == [("a", "w2"), ("b", "w1"), ("c", None)]


def test_a_fenced_append_is_refused_once_the_lease_moved_on_and_writes_nothing(store) -> None:
    leases = LeaseTable(store)
    [old] = leases.acquire("w1", ["mission:m1"], ttl=0.2)
    store.append("mission-m1", [WorkerHeartbeat("w1")], ANY_VERSION, fence=old.lease.fence)
    time.sleep(0.3)
    [new] = leases.acquire("w2", ["mission:m1"], ttl=60)
    before = store.last_position()
    with pytest.raises(FencingError, match=r"lease 'mission:m1' epoch 1 .*epoch 2, holder 'w2'"):
        store.append("mission-m1", [WorkerHeartbeat("w1")], ANY_VERSION, fence=old.lease.fence)
    assert store.last_position() == before
    store.append("mission-m1", [WorkerHeartbeat("w2")], ANY_VERSION, fence=new.lease.fence)
    with pytest.raises(FencingError, match="no such lease"):
        store.append("mission-m2", [WorkerHeartbeat("w1")], ANY_VERSION, fence=Fence("mission:m2", 1))
    written = store.read_stream("mission-m1")
    assert [(r.event.worker_id, r.metadata["epoch"]) for r in written] == [("w1", 1), ("w2", 2)]


def test_concurrent_claims_never_give_one_lease_to_two_workers(store) -> None:
    names = [f"mission:m{i:02d}" for i in range(40)]
    got: dict[str, list[str]] = {}
    lock = threading.Lock()

    def claim(worker: str) -> None:
        mine = LeaseTable(store).acquire(worker, names, ttl=60, limit=15)
        with lock:
            for a in mine:
                got.setdefault(a.lease.name, []).append(worker)

    threads = [threading.Thread(target=claim, args=(f"w{i}",)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert all(len(holders) == 1 for holders in got.values()), got
    rows = {x.name: x.holder for x in LeaseTable(store).leases("mission:")}
    assert {n: h[0] for n, h in got.items()} == {n: h for n, h in rows.items() if h is not None}
