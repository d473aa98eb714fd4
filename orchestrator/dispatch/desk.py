"""The dispatcher over a live log: a `FleetBook` kept up with the store, its decisions made under a lock.

The API asks it where a goal named without a robot goes; the world's owner asks it,
every step, which queued work must move (`reassign`), and appends the answer. It
holds no lease and writes nothing itself.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from orchestrator.dispatch.assign import DispatchPolicy
from orchestrator.dispatch.book import FleetBook
from orchestrator.events import TaskAssigned, TaskReassigned
from orchestrator.store import EventStore, RecordedEvent


class DispatchDesk:
    """See the module docstring."""

    def __init__(
        self,
        store: EventStore,
        policy: DispatchPolicy | None = None,
        start: Callable[[DispatchPolicy], FleetBook | None] | None = None,
    ) -> None:
        self.store = store
        self.book = FleetBook(policy or DispatchPolicy())
        self._lock = threading.Lock()
        #: Where the first catch-up starts: a book folded to some position (a checkpoint's), else the log's start.
        self._start = start

    def catch_up(self) -> None:
        """Fold what the log gained since the last look."""
        with self._lock:
            self._catch_up()

    def _catch_up(self) -> None:
        if self._start is not None and self.book.position == 0:
            started = self._start(self.book.policy)
            self._start = None
            if started is not None:
                self.book = started
        new = self.store.read_all(self.book.position + 1)
        if new:
            self.book.fold(new)

    def fold(self, records: Sequence[RecordedEvent]) -> None:
        """Fold records a caller read anyway (a worker's loop), in position order."""
        with self._lock:
            self.book.fold(records)

    def assign(self, mission_id: str, orders: Sequence[Mapping[str, Any]]) -> TaskAssigned:
        """The TaskAssigned of a new goal, decided on the log as it is now."""
        with self._lock:
            self._catch_up()
            return self.book.assign_goal(mission_id, orders)

    def reassign(self) -> list[TaskReassigned]:
        """The work to move now (see `FleetBook.reassignments`), on what was folded."""
        with self._lock:
            return self.book.reassignments()

    def robots(self) -> list[str]:
        with self._lock:
            return self.book.known_robots()


__all__ = ["DispatchDesk"]
