"""Replay of the dispatcher's decisions: every TaskAssigned and TaskReassigned re-derived from the log prefix it read.

One `FleetBook` folds the log forward; at each recorded decision it has folded exactly
the records through the decision's `inputs_through` (under the policy it recorded) and
decides again: a goal's assignment from that prefix and the goal, a batch of
re-assignments (the ones sharing an `inputs_through`) from that prefix alone. The first
mismatch is a `Divergence`. It writes nothing.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

from orchestrator.dispatch.assign import DispatchPolicy
from orchestrator.dispatch.book import FleetBook
from orchestrator.events import GoalAccepted, TaskAssigned, TaskReassigned
from orchestrator.runtime.divergence import Divergence, comparable
from orchestrator.store import RecordedEvent


@dataclass(frozen=True)
class DispatchReport:
    """How the dispatcher's replay went: decisions compared, the first divergence if any."""

    decisions: int
    divergence: Divergence | None

    @property
    def identical(self) -> bool:
        return self.divergence is None

    def describe(self) -> str:
        if self.divergence is not None:
            return self.divergence.describe()
        return f"dispatch: identical ({self.decisions} decisions)"


def verify_dispatch(records: Sequence[RecordedEvent]) -> DispatchReport:
    """Re-derive every dispatch decision of `records` (decoded, in position order) and compare."""
    book = FleetBook()
    goals = {r.event.mission_id: r for r in records if isinstance(r.event, GoalAccepted)}
    decisions = [r for r in records if isinstance(r.event, TaskAssigned | TaskReassigned)]
    index, matched = 0, 0
    i = 0
    while i < len(decisions):
        r = decisions[i]
        event = r.event
        assert isinstance(event, TaskAssigned | TaskReassigned)
        while index < len(records) and records[index].position <= event.inputs_through:
            book.fold([records[index]])
            index += 1
        book.position = max(book.position, event.inputs_through)
        if event.policy:
            book.policy = DispatchPolicy.from_payload(event.policy)
        if isinstance(event, TaskAssigned):
            goal = goals.get(event.mission_id)
            orders = [dict(o) for o in goal.event.orders] if goal is not None else []  # type: ignore[union-attr]
            expected = [book.assign_goal(event.mission_id, orders)]
            batch = [r]
        else:
            batch = [d for d in decisions[i:] if isinstance(d.event, TaskReassigned)
                     and d.event.inputs_through == event.inputs_through]  # fmt: skip
            expected = book.reassignments()
        for k, recorded in enumerate(batch):
            again = expected[k] if k < len(expected) else None
            want = comparable(dataclasses.asdict(recorded.event))  # type: ignore[call-overload]
            got = None if again is None else comparable(dataclasses.asdict(again))
            if got != want:
                return DispatchReport(
                    matched,
                    Divergence(
                        mission_id=want.get("mission_id", ""),
                        position=recorded.position,
                        after_position=event.inputs_through,
                        stream_id=recorded.stream_id,
                        expected_type=recorded.event_type,
                        actual_type=None if again is None else type(again).__name__,
                        expected=want,
                        actual=got,
                        note="the dispatcher decides otherwise on the same log prefix",
                    ),
                )
            matched += 1
        i += len(batch)
    return DispatchReport(matched, None)


__all__ = ["DispatchReport", "verify_dispatch"]
