"""A planner that answers from a recorded mission log: how a fold re-derives planning without planning.

`RecordedPlanner` returns the recorded planner outcomes (PlanProduced, PlanNotFound,
PlanningTimedOut, PlannerCrashed) in order; asked about a different task (another
input hash) it answers with that hash, so the re-derived event differs from the
recorded one exactly where the question changed. It plans nothing.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable

from orchestrator.events import Event, PlannerCrashed, PlanningTimedOut, PlanNotFound, PlanProduced
from orchestrator.planning import NoPlanFound, PlanFound, PlannerFailure, PlanningTimeout, PlanOutcome
from orchestrator.planning.problem import PlanningTask
from orchestrator.store import RecordedEvent
from orchestrator.vocabulary import REPAIR_PLANNER


def planner_outcome(event: Event) -> PlanOutcome | None:
    """The planner outcome a recorded event holds (None: not a planner's output)."""
    if isinstance(event, PlanProduced) and event.planner != REPAIR_PLANNER:
        return PlanFound(
            event.actions, event.cost, event.planner, event.planner_version, event.wall_time, event.input_hash
        )
    if isinstance(event, PlanNotFound):
        return NoPlanFound(event.planner, event.reason, event.input_hash, event.wall_time)
    if isinstance(event, PlanningTimedOut):
        return PlanningTimeout(event.planner, event.time_limit, event.input_hash)
    if isinstance(event, PlannerCrashed) and event.input_hash:  # no hash: the task was never built
        return PlannerFailure(event.planner, event.exit_code, event.detail, event.input_hash)
    return None


class RecordedPlanner:
    """Planner returning the recorded outcomes in order (see module docstring)."""

    def __init__(self, decisions: Iterable[RecordedEvent]) -> None:
        events = [r.event for r in decisions]
        self._outcomes = deque(o for o in map(planner_outcome, events) if o is not None)
        crashed = [e.planner for e in events if isinstance(e, PlannerCrashed) and not e.input_hash]
        self.name = crashed[0] if crashed else "recorded"

    @property
    def remaining(self) -> int:
        """Recorded outcomes not handed out yet."""
        return len(self._outcomes)

    def plan(self, task: PlanningTask, time_limit: float = 60.0, memory_limit_mb: int = 2048) -> PlanOutcome:
        asked = task.input_hash
        if not self._outcomes:
            return PlannerFailure(self.name, 0, "replay: the log records no further planner run", asked)
        outcome = self._outcomes.popleft()
        if outcome.input_hash == asked:
            return outcome
        if isinstance(outcome, PlanFound):
            return PlanFound(
                outcome.actions, outcome.cost, outcome.planner, outcome.planner_version, outcome.wall_time, asked
            )
        return PlannerFailure(outcome.planner, 0, "replay: the planner was asked another task", asked)


__all__ = ["RecordedPlanner", "planner_outcome"]
