"""What differs between database families: the write lock, change notification, waiting."""

from __future__ import annotations

import abc
import contextlib
from collections.abc import Iterator
from typing import TYPE_CHECKING

import sqlalchemy as sa

if TYPE_CHECKING:
    from orchestrator.store.sql import SqlEventStore


class Dialect(abc.ABC):
    """Backend-specific behaviour of `SqlEventStore`."""

    name: str

    @abc.abstractmethod
    def write_transaction(self, engine: sa.Engine) -> contextlib.AbstractContextManager[sa.Connection]:
        """A transaction holding the store-wide write lock until it commits or rolls back."""

    def after_append(self, conn: sa.Connection, last_position: int) -> None:
        """Called inside the append transaction after the rows are inserted."""

    @abc.abstractmethod
    def wait_for_events(self, store: SqlEventStore, after_position: int, timeout: float) -> None:
        """Block until an event after `after_position` may exist, or `timeout` passes."""

    def close(self) -> None:
        """Release dialect-held resources (listen connections)."""


@contextlib.contextmanager
def engine_transaction(engine: sa.Engine) -> Iterator[sa.Connection]:
    with engine.begin() as conn:
        yield conn
