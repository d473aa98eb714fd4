"""Presence: a worker's live database session, so that its leases are free soon after it dies.

A lease alone frees a dead holder's roles only when its TTL runs out. On PostgreSQL each
worker also holds a session-level advisory lock (`PRESENCE_KEY`, hashtext(holder)) on a
connection of its own for as long as it lives. The server drops the lock the moment that
session ends: a process killed with SIGKILL, or its host's kernel, closes the socket.
Other workers read `pg_locks` to see which holders are present (`ABSENT_SQL`).

A connection can also be dropped while the process lives (`pg_terminate_backend`, a
restart). So the thread that keeps the lock waits on the connection's socket and re-makes
the connection at once, and a taker treats a holder as gone only after it has seen it
absent for a grace period (`LeasedClaims`). Epochs still fence whatever is taken, and the
TTL remains the rule wherever presence cannot be known (SQLite, a holder whose host
vanished without closing its sockets).
"""

from __future__ import annotations

import contextlib
import select
import threading

import psycopg

from orchestrator.log import get_logger

log = get_logger("store.presence")

#: First key of the presence advisory locks ("amrp" in ASCII); the second is hashtext(holder).
PRESENCE_KEY = 0x616D7270
#: Wall seconds between two attempts to re-make a lost presence connection.
RECONNECT_EVERY = 0.1

#: SQL condition, on a `leases` row, that no session holds its holder's presence lock.
ABSENT_SQL = (
    "NOT EXISTS (SELECT 1 FROM pg_locks l WHERE l.locktype = 'advisory' "
    f"AND l.classid = {PRESENCE_KEY} AND l.objid = hashtext(leases.holder)::oid AND l.objsubid = 2)"
)


class SessionPresence:
    """Holds `holder`'s presence lock on a connection of its own, from a daemon thread, until `close`."""

    def __init__(self, conninfo: str, holder: str) -> None:
        self._conninfo = conninfo
        self.holder = holder
        self._stop = threading.Event()
        self._held = threading.Event()
        self._warned = False
        self._thread = threading.Thread(target=self._keep, name=f"{holder}-presence", daemon=True)
        self._thread.start()

    @property
    def held(self) -> bool:
        """Whether the lock is held right now (False while the connection is being re-made)."""
        return self._held.is_set()

    def wait_held(self, timeout: float) -> bool:
        return self._held.wait(timeout)

    def close(self) -> None:
        """Let the lock go (the connection closes): from now on the holder looks absent."""
        self._stop.set()
        self._thread.join(5.0)

    def _keep(self) -> None:
        while not self._stop.is_set():
            try:
                conn = psycopg.connect(self._conninfo, autocommit=True, connect_timeout=5)
            except psycopg.Error:
                self._stop.wait(RECONNECT_EVERY)
                continue
            try:
                self._hold(conn)
            except (psycopg.Error, OSError) as exc:
                text = str(exc).strip()
                log.debug("presence.lost", holder=self.holder, error=text.splitlines()[0] if text else repr(exc))
            finally:
                self._held.clear()
                with contextlib.suppress(Exception):
                    conn.close()
            self._stop.wait(RECONNECT_EVERY)

    def _hold(self, conn: psycopg.Connection) -> None:
        row = conn.execute("SELECT pg_try_advisory_lock(%s, hashtext(%s))", (PRESENCE_KEY, self.holder)).fetchone()
        if not (row and row[0]):
            # Another session holds it: this holder's id is in use twice, or two ids share a hash.
            # Either way the holder looks present to everyone, so its leases fall back to the TTL.
            if not self._warned:
                log.warning("presence.taken", holder=self.holder, detail="another session holds this holder's lock")
                self._warned = True
            self._stop.wait(1.0)
            return
        self._held.set()
        while not self._stop.is_set():
            # The socket turns readable when the server ends the session (or sends anything).
            readable, _, _ = select.select([conn.fileno()], [], [], 1.0)
            if readable or conn.broken:
                conn.execute("SELECT 1")  # raises when the session is gone


__all__ = ["ABSENT_SQL", "PRESENCE_KEY", "SessionPresence"]
