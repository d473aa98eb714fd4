"""Which roles a worker holds: the world, and missions, as leases with fencing epochs.

`LeasedClaims` keeps them in the store's `leases` table (any number of workers on one
database; expiry on the database server's clock). A lease taken (fresh, released or
expired) is recorded as `LeaseTaken` in `system`, so the log says who held what from
when; renewing one writes nothing to the log. `SoleClaims` is the only worker of a
store without a lease table: everything is its own, unfenced.
"""

from __future__ import annotations

from typing import Protocol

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


class SoleClaims:
    """The only worker: every lease is its own, unfenced; nothing to renew or release."""

    def take(self, worker_id: str, names: list[str], limit: int) -> dict[str, Fence | None]:
        return dict.fromkeys(names[:limit])

    def renew(self, worker_id: str, held: dict[str, Fence | None]) -> set[str]:
        return set()

    def release(self, worker_id: str, held: dict[str, Fence | None]) -> None:
        return None


class LeasedClaims:
    """Leases in the store's `leases` table, `ttl` seconds at a time (see module docstring)."""

    def __init__(self, store: EventStore, *, ttl: float = 10.0) -> None:
        self.store = store
        self.table = LeaseTable(store)
        self.ttl = ttl

    def take(self, worker_id: str, names: list[str], limit: int) -> dict[str, Fence | None]:
        if limit <= 0 or not names:
            return {}
        out: dict[str, Fence | None] = {}
        for item in self.table.acquire(worker_id, names, self.ttl, limit=limit):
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
        return self.table.renew(worker_id, {n: f.epoch for n, f in held.items() if f is not None}, self.ttl)

    def release(self, worker_id: str, held: dict[str, Fence | None]) -> None:
        self.table.release(worker_id, {n: f.epoch for n, f in held.items() if f is not None})


def default_claims(store: EventStore, ttl: float = 10.0) -> Claims:
    """Leases where the store has a lease table (SQL stores), else the sole worker's claims."""
    try:
        return LeasedClaims(store, ttl=ttl)
    except OrchestratorError:
        return SoleClaims()


__all__ = ["WORLD_LEASE", "Claims", "LeasedClaims", "SoleClaims", "default_claims", "mission_lease"]
