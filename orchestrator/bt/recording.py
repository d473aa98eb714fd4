"""Turn a tree's ticks into TreeTicked events, folding ticks that change nothing.

A tick with transitions becomes one event carrying them and the number of
quiet ticks before it, so every tick's number is recoverable from the log
while a long wait costs no events. It builds events; it does not store them.
"""

from __future__ import annotations

from orchestrator.bt.core import Transition
from orchestrator.bt.tree import Tree, as_event_transitions
from orchestrator.events import TreeTicked


class TickRecorder:
    """Ticks a tree and returns a TreeTicked event, or None for a quiet tick."""

    def __init__(self, mission_id: str, tree: Tree) -> None:
        self.mission_id = mission_id
        self.tree = tree
        self._quiet = 0

    @property
    def pending_quiet_ticks(self) -> int:
        """Quiet ticks not yet carried by an event."""
        return self._quiet

    def tick(self) -> TreeTicked | None:
        """Tick the tree once; an event if its statuses changed."""
        return self._record(self.tree.tick())

    def halt(self) -> TreeTicked | None:
        """Halt the tree (e.g. before dropping it); an event if any node was not IDLE.

        A halt is not a tick: the event's `tick` repeats the last tick's number.
        """
        return self._record(self.tree.halt())

    def flush(self) -> TreeTicked | None:
        """An event with no transitions for the pending quiet ticks (at mission end), if any."""
        if not self._quiet:
            return None
        return self._record([], force=True)

    def _record(self, transitions: list[Transition], *, force: bool = False) -> TreeTicked | None:
        if not transitions and not force:
            self._quiet += 1
            return None
        event = TreeTicked(
            mission_id=self.mission_id,
            tick=self.tree.tick_count,
            idle_ticks=self._quiet,
            transitions=as_event_transitions(transitions),
        )
        self._quiet = 0
        return event
