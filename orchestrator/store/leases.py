"""Leases: a named role (a mission, the projector) held by one worker until it expires.

A lease row holds its holder, an expiry on the database server's clock (one clock
for every worker, whatever their hosts say) and a fencing epoch that grows by one
on every acquisition. Appends that carry a `Fence` (lease, epoch) are refused by
the store once the epoch moved on (`SqlEventStore.append`), so a worker whose lease
was taken over cannot write another event for what it held, even if it does not
know yet. On PostgreSQL a holder that died is seen at once (`presence.py`), so its
leases need not wait for the TTL. Acquisition is `SELECT ... FOR UPDATE SKIP LOCKED`
on PostgreSQL (workers never wait on each other's candidates) and `BEGIN IMMEDIATE`
on SQLite.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from orchestrator.errors import ConfigurationError
from orchestrator.store.base import EventStore, Fence
from orchestrator.store.connection import in_transaction, reading

#: Lease names of missions are this prefix and the mission id.
MISSION_LEASE = "mission:"
#: The lease of the world's owner (the one process that runs the fleet's simulation).
WORLD_LEASE = "world"


@dataclass(frozen=True, slots=True)
class Lease:
    """One lease row; `expires_at` is seconds since the epoch on the database server's clock."""

    name: str
    holder: str | None
    epoch: int
    expires_at: float
    address: str | None = None

    @property
    def fence(self) -> Fence:
        return Fence(self.name, self.epoch)


@dataclass(frozen=True, slots=True)
class Acquired:
    """A lease just acquired (or renewed, if `previous_holder` is the holder itself)."""

    lease: Lease
    previous_holder: str | None


class LeaseTable:
    """The `leases` table of a SQL event store (see module docstring)."""

    def __init__(self, store: EventStore) -> None:
        inner = store
        while not hasattr(inner, "engine") and hasattr(inner, "inner"):
            inner = inner.inner  # a wrapping store (metrics)
        if not hasattr(inner, "engine"):
            raise ConfigurationError(f"{type(store).__name__} has no lease table (a SQL event store has)")
        self._engine = inner.engine
        self._dialect = inner.dialect  # type: ignore[attr-defined]
        self._url = inner.url_for_display
        self._p = self._dialect.placeholder
        self._now = self._dialect.now_sql

    def _run(self, work, doing: str = "update the leases") -> Any:
        """`work(cursor)` in one lease-table transaction (StoreUnavailable when the database is away)."""
        return in_transaction(self._engine, self._dialect, self._dialect.begin_lease, work, url=self._url, doing=doing)

    def acquire(
        self,
        holder: str,
        names: Iterable[str],
        ttl: float,
        *,
        limit: int | None = None,
        address: str | None = None,
        steal_from: Iterable[str] = (),
    ) -> list[Acquired]:
        """Take the free, expired or already own leases among `names` (at most `limit`), in name order,
        and those of the holders in `steal_from` that are absent right now (`presence.py`).

        A lease that changes hands gets epoch + 1; one already held is renewed with its
        epoch. Rows are created on first sight. Leases another transaction is taking
        right now are skipped, not waited for.
        """
        wanted = sorted(set(names))
        if not wanted:
            return []
        p, now = self._p, self._now
        marks = ", ".join([p] * len(wanted))
        gone = sorted(set(steal_from) - {holder}) if self._dialect.absent_sql else []
        steal = f" OR (holder IN ({', '.join([p] * len(gone))}) AND {self._dialect.absent_sql})" if gone else ""
        select = (
            f"SELECT name, holder, epoch FROM leases WHERE name IN ({marks}) "
            f"AND (holder IS NULL OR holder = {p} OR expires_at < {now}{steal}) ORDER BY name"
            + (f" LIMIT {int(limit)}" if limit is not None else "")
            + self._dialect.skip_locked
        )
        update = (
            f"UPDATE leases SET holder = {p}, epoch = {p}, expires_at = {now} + {p}, address = {p} "
            f"WHERE name = {p} RETURNING expires_at"
        )

        def work(cursor) -> list[Acquired]:
            cursor.executemany(
                f"INSERT INTO leases (name, holder, epoch, expires_at) VALUES ({p}, NULL, 0, 0) "
                "ON CONFLICT (name) DO NOTHING",
                [(n,) for n in wanted],
            )
            cursor.execute(select, (*wanted, holder, *gone))
            out = []
            for name, previous, epoch in cursor.fetchall():
                epoch = epoch if previous == holder else epoch + 1
                cursor.execute(update, (holder, epoch, float(ttl), address, name))
                (expires_at,) = cursor.fetchone()
                out.append(Acquired(Lease(name, holder, epoch, expires_at, address), previous))
            return out

        return self._run(work)

    def presence(self, holder: str) -> Any:
        """Start holding `holder`'s presence (a `SessionPresence`; None where presence is not known)."""
        return self._dialect.presence(holder)

    def presence_of_holders(self, names: Iterable[str], holder: str) -> dict[str, bool]:
        """Whether each holder, other than `holder`, of unexpired leases among `names` has its session
        (`presence.py`); empty where presence is not known."""
        wanted = sorted(set(names))
        if not wanted or not self._dialect.absent_sql:
            return {}
        p, now = self._p, self._now

        def work(cursor) -> dict[str, bool]:
            cursor.execute(
                f"SELECT DISTINCT holder, {self._dialect.absent_sql} FROM leases "
                f"WHERE name IN ({', '.join([p] * len(wanted))}) AND holder IS NOT NULL AND holder <> {p} "
                f"AND expires_at >= {now}",
                (*wanted, holder),
            )
            return {row[0]: not row[1] for row in cursor.fetchall()}

        return reading(self._engine, self._dialect, work, url=self._url, doing="read the holders' presence")

    def renew(self, holder: str, held: Mapping[str, int], ttl: float) -> set[str]:
        """Extend `holder`'s leases `held` (name -> epoch) in one statement; the names it no longer holds.

        This is the heartbeat: it writes the lease table only, never the log. A lease is lost
        when another holder took it (its epoch moved on) or it was released; an expired lease
        nobody took yet is renewed. Safe to repeat (`retry_unavailable`).
        """
        if not held:
            return set()
        p, now = self._p, self._now
        names = sorted(held)
        pairs = ", ".join([f"({p}, {p})"] * len(names))
        sql = (
            f"UPDATE leases SET expires_at = {now} + {p} "
            f"WHERE holder = {p} AND (name, epoch) IN (VALUES {pairs}) RETURNING name"
        )
        params: list[object] = [float(ttl), holder]
        for name in names:
            params += [name, int(held[name])]

        def work(cursor) -> set[str]:
            cursor.execute(sql, params)
            return set(names) - {row[0] for row in cursor.fetchall()}

        return self._run(work, f"renew {len(names)} lease(s) of {holder!r}")

    def release(self, holder: str, held: Mapping[str, int]) -> None:
        """Give leases back (free at once for the next taker); ones already taken over are left alone."""
        if not held:
            return
        p = self._p

        def work(cursor) -> None:
            cursor.executemany(
                f"UPDATE leases SET holder = NULL, expires_at = 0 WHERE name = {p} AND holder = {p} AND epoch = {p}",
                [(name, holder, held[name]) for name in sorted(held)],
            )

        self._run(work)

    def restore(self, name: str, epoch: int) -> Fence:
        """Set lease `name` free at `epoch` (importing a log its holders wrote); the fence of that epoch."""
        p = self._p

        def work(cursor) -> None:
            cursor.execute(
                f"INSERT INTO leases (name, holder, epoch, expires_at) VALUES ({p}, NULL, {p}, 0) "
                "ON CONFLICT (name) DO UPDATE SET holder = NULL, epoch = excluded.epoch, expires_at = 0",
                (name, int(epoch)),
            )

        self._run(work)
        return Fence(name, int(epoch))

    def leases(self, prefix: str = "") -> list[Lease]:
        """Every lease whose name starts with `prefix`, in name order."""
        p = self._p

        def work(cursor) -> list[Lease]:
            cursor.execute(
                f"SELECT name, holder, epoch, expires_at, address FROM leases "
                f"WHERE substr(name, 1, {len(prefix)}) = {p} ORDER BY name",
                (prefix,),
            )
            return [Lease(*row) for row in cursor.fetchall()]

        return reading(self._engine, self._dialect, work, url=self._url, doing="read the leases")

    def server_time(self) -> float:
        """The database server's clock, the one expiries are on."""

        def work(cursor) -> float:
            cursor.execute(f"SELECT {self._now}")
            return float(cursor.fetchone()[0])

        return reading(self._engine, self._dialect, work, url=self._url, doing="read the server clock")


__all__ = ["MISSION_LEASE", "Acquired", "Lease", "LeaseTable"]
