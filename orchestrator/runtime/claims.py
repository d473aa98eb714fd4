"""Which roles a worker holds: the world, and missions, as leases with fencing epochs.

`LeasedClaims` keeps them in the store's `leases` table (any number of workers on one
database; expiry on the database server's clock). A lease taken (fresh, released or
expired) is recorded as `LeaseTaken` in `system`, so the log says who held what from
when; renewing one writes nothing to the log. `SoleClaims` is the only worker of a
store without a lease table: everything is its own, unfenced.

Where the store knows its workers' sessions (PostgreSQL, `store/presence.py`), a worker
holds its presence while it holds or takes leases, and takes over the leases of a holder
it has seen absent at two looks at least `grace` seconds apart, without waiting for their
TTL: a worker killed with SIGKILL hands its roles on within about two of the takers' heartbeats.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any, Protocol

from orchestrator.errors import OrchestratorError
from orchestrator.events import LeaseTaken
from orchestrator.store import ANY_VERSION, EventStore, Fence
from orchestrator.store.leases import MISSION_LEASE, WORLD_LEASE, LeaseTable
from orchestrator.vocabulary import SYSTEM_STREAM


def mission_lease(mission_id: str) -> str:
    return MISSION_LEASE + mission_id


class Claims(Protocol):
    """Takes, renews and gives back named leases for a worker."""

    def take(self, worker_id: str, names: list[str], limit: int) -> dict[str, Fence | None]: ...

    def renew(self, worker_id: str, held: dict[str, Fence | None]) -> set[str]: ...

    def release(self, worker_id: str, held: dict[str, Fence | None]) -> None: ...

    def leave(self, worker_id: str) -> None:
        """The worker holds nothing now: its presence (if any) ends until it takes a lease again."""


class SoleClaims:
    """The only worker: every lease is its own, unfenced; nothing to renew or release."""

    def take(self, worker_id: str, names: list[str], limit: int) -> dict[str, Fence | None]:
        return dict.fromkeys(names[:limit])

    def renew(self, worker_id: str, held: dict[str, Fence | None]) -> set[str]:
        return set()

    def release(self, worker_id: str, held: dict[str, Fence | None]) -> None:
        return None

    def leave(self, worker_id: str) -> None:
        return None


#: Wall seconds a holder must be seen absent before its leases are taken (its connection may be
#: being re-made, which takes milliseconds while the database is up).
PRESENCE_GRACE = 0.4


class LeasedClaims:
    """Leases in the store's `leases` table, `ttl` seconds at a time (see module docstring)."""

    def __init__(
        self,
        store: EventStore,
        *,
        ttl: float = 10.0,
        grace: float = PRESENCE_GRACE,
        wall: Callable[[], float] = time.monotonic,
    ) -> None:
        self.store = store
        self.table = LeaseTable(store)
        self.ttl = ttl
        self.grace = grace
        self.wall = wall
        self._presence: Any = None
        self._presence_lock = threading.Lock()  # take (the loop) and renew (the renewals' thread)
        #: holder -> when this worker first saw it absent (forgotten once it is seen present).
        self._absent_since: dict[str, float] = {}

    def _present(self, worker_id: str) -> None:
        with self._presence_lock:
            if self._presence is None:
                self._presence = self.table.presence(worker_id)

    def _gone(self, worker_id: str, names: list[str]) -> set[str]:
        """The holders of `names` seen absent at two looks `grace` apart, this one and an earlier one."""
        now = self.wall()
        gone = set()
        for holder, present in self.table.presence_of_holders(names, worker_id).items():
            if present:
                self._absent_since.pop(holder, None)
            elif now - self._absent_since.setdefault(holder, now) >= self.grace:
                gone.add(holder)
        return gone

    def take(self, worker_id: str, names: list[str], limit: int) -> dict[str, Fence | None]:
        if limit <= 0 or not names:
            return {}
        self._present(worker_id)
        out: dict[str, Fence | None] = {}
        gone = self._gone(worker_id, names)
        for item in self.table.acquire(worker_id, names, self.ttl, limit=limit, steal_from=gone):
            out[item.lease.name] = item.lease.fence
            if item.previous_holder != worker_id:
                self.store.append(
                    SYSTEM_STREAM,
                    [LeaseTaken(item.lease.name, worker_id, item.lease.epoch, item.previous_holder)],
                    ANY_VERSION,
                    correlation_id=worker_id,
                )
        return out

    def renew(self, worker_id: str, held: dict[str, Fence | None]) -> set[str]:
        if held:
            self._present(worker_id)
        return self.table.renew(worker_id, {n: f.epoch for n, f in held.items() if f is not None}, self.ttl)

    def release(self, worker_id: str, held: dict[str, Fence | None]) -> None:
        self.table.release(worker_id, {n: f.epoch for n, f in held.items() if f is not None})

    def leave(self, worker_id: str) -> None:
        with self._presence_lock:
            presence, self._presence = self._presence, None
        if presence is not None:
            presence.close()


def default_claims(store: EventStore, ttl: float = 10.0) -> Claims:
    """Leases where the store has a lease table (SQL stores), else the sole worker's claims."""
    try:
        return LeasedClaims(store, ttl=ttl)
    except OrchestratorError:
        return SoleClaims()


__all__ = ["WORLD_LEASE", "Claims", "LeasedClaims", "SoleClaims", "default_claims", "mission_lease"]
