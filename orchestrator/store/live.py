"""Live state: the newest value of a named piece of state that is not history, overwritten in place.

The world's owner publishes its sim time and every robot's pose here a few times a
second (`live_state` row `world`); workers that do not host the world tick their
missions up to that sim time, and the API's views and event stream read the poses.
None of it is the log: decisions never read it (they read the world's events), it
is never replayed, and a row written under an older fencing epoch than the one it
holds is ignored, so an owner that lost its role cannot move the clock back.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import orjson
import sqlalchemy as sa

from orchestrator.errors import ConfigurationError
from orchestrator.store.base import EventStore
from orchestrator.store.faults import translate


@dataclass(frozen=True, slots=True)
class LiveValue:
    name: str
    epoch: int
    sim_time: float
    payload: dict[str, Any]
    updated_at: float


def sql_engine(store: EventStore, table: str) -> tuple[sa.Engine, str]:
    """The SQLAlchemy engine under `store` (through wrapping stores) and its URL for messages;
    ConfigurationError for a store without tables (`table` names the one asked for)."""
    inner = store
    while not hasattr(inner, "engine") and hasattr(inner, "inner"):
        inner = inner.inner  # a wrapping store (metrics)
    if not hasattr(inner, "engine"):
        raise ConfigurationError(f"{type(store).__name__} has no {table} table (a SQL event store has)")
    return inner.engine, getattr(inner, "url_for_display", "the event store")


class LiveTable:
    """The `live_state` table of a SQL event store (see module docstring)."""

    def __init__(self, store: EventStore) -> None:
        self._engine, self._url = sql_engine(store, "live_state")
        self._put = sa.text(
            "INSERT INTO live_state (name, epoch, sim_time, payload, updated_at) "
            "VALUES (:name, :epoch, :sim_time, :payload, :updated_at) "
            "ON CONFLICT (name) DO UPDATE SET epoch = excluded.epoch, sim_time = excluded.sim_time, "
            "payload = excluded.payload, updated_at = excluded.updated_at "
            "WHERE live_state.epoch <= excluded.epoch"
        )
        self._get = sa.text("SELECT name, epoch, sim_time, payload, updated_at FROM live_state WHERE name = :name")

    def put(self, name: str, epoch: int, sim_time: float, payload: dict[str, Any]) -> None:
        """Overwrite `name` (unless it holds a newer epoch); StoreUnavailable while the database is away."""
        values = {
            "name": name,
            "epoch": int(epoch),
            "sim_time": float(sim_time),
            "payload": orjson.dumps(payload).decode(),
            "updated_at": time.time(),  # for people reading the table; nothing decides on it
        }
        try:
            with self._engine.begin() as conn:
                conn.execute(self._put, values)
        except Exception as exc:
            raise translate(exc, self._url, f"write live state {name!r}") from exc

    def get(self, name: str) -> LiveValue | None:
        """The newest value of `name`, or None; StoreUnavailable while the database is away."""
        try:
            with self._engine.connect() as conn:
                row = conn.execute(self._get, {"name": name}).first()
        except Exception as exc:
            raise translate(exc, self._url, f"read live state {name!r}") from exc
        if row is None:
            return None
        return LiveValue(
            row.name, int(row.epoch), float(row.sim_time), orjson.loads(row.payload), float(row.updated_at)
        )


__all__ = ["LiveTable", "LiveValue", "sql_engine"]
