"""Checkpoints: state derived from the log, folded up to a position and kept so a reader starts there.

A checkpoint is a cache, never history: the log alone decides, a row can be deleted
at any time, and a reader that finds none (or one it cannot read) folds the log from
its start. Rows are named by what they hold (`fleet-index`: a worker's index of the
log) and keyed by the position they were folded through; a name keeps its newest
few, so a reader that needs the state as of an earlier position (a mission's start)
can pick the newest one at or before it.
"""

from __future__ import annotations

import time

import sqlalchemy as sa

from orchestrator.errors import OrchestratorError
from orchestrator.store.base import EventStore
from orchestrator.store.faults import translate
from orchestrator.store.live import sql_engine


class CheckpointTable:
    """The `checkpoints` table of a SQL event store (see module docstring)."""

    def __init__(self, store: EventStore) -> None:
        self._engine, self._url = sql_engine(store, "checkpoints")
        self._put = sa.text(
            "INSERT INTO checkpoints (name, position, payload, written_at) "
            "VALUES (:name, :position, :payload, :written_at) "
            "ON CONFLICT (name, position) DO UPDATE SET payload = excluded.payload, written_at = excluded.written_at"
        )
        self._prune = sa.text(
            "DELETE FROM checkpoints WHERE name = :name AND position < ("
            "SELECT MIN(position) FROM (SELECT position FROM checkpoints WHERE name = :name "
            "ORDER BY position DESC LIMIT :keep) AS newest)"
        )
        self._positions = sa.text(
            "SELECT position FROM checkpoints WHERE name = :name AND position <= :at_most ORDER BY position DESC"
        )
        self._get = sa.text("SELECT payload FROM checkpoints WHERE name = :name AND position = :position")

    def put(self, name: str, position: int, payload: bytes, *, keep: int = 8) -> None:
        """Store `payload` as `name` folded through `position`, keeping the newest `keep` of `name`."""
        values = {"name": name, "position": int(position), "payload": payload, "written_at": time.time()}
        try:
            with self._engine.begin() as conn:
                conn.execute(self._put, values)
                conn.execute(self._prune, {"name": name, "keep": max(1, int(keep))})
        except Exception as exc:
            raise translate(exc, self._url, f"write checkpoint {name!r}") from exc

    def positions(self, name: str, at_most: int | None = None) -> list[int]:
        """The positions `name` is kept at (at most `at_most`), newest first."""
        bound = 2**63 - 1 if at_most is None else int(at_most)
        try:
            with self._engine.connect() as conn:
                return [int(p) for (p,) in conn.execute(self._positions, {"name": name, "at_most": bound})]
        except Exception as exc:
            raise translate(exc, self._url, f"list checkpoints {name!r}") from exc

    def get(self, name: str, position: int) -> bytes | None:
        """The payload of `name` at `position` (None: pruned or never written)."""
        try:
            with self._engine.connect() as conn:
                row = conn.execute(self._get, {"name": name, "position": int(position)}).first()
        except Exception as exc:
            raise translate(exc, self._url, f"read checkpoint {name!r}") from exc
        return None if row is None else bytes(row.payload)


def checkpoint_table(store: EventStore) -> CheckpointTable | None:
    """The store's checkpoints table, None for a store without tables (in memory): nothing is kept."""
    try:
        return CheckpointTable(store)
    except OrchestratorError:
        return None


__all__ = ["CheckpointTable", "checkpoint_table"]
