"""A batch's world deltas netted into the fewest store edits (pure: no store access).

Folding event by event would remove and re-add a robot's pose once per observation;
a batch only needs the net effect. Between two world resets the deltas of a batch
come down to: remove every (subject, predicate) that any of them removes, then add
every triple not removed again by a later delta. That is exact, whatever the store
held: a removed pair ends with what was added after its last removal, any other
pair with what it had plus what was added. A reset starts a new segment, so the
edits before it keep their place.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

from orchestrator.knowledge.world_delta import WorldDelta


@dataclass(slots=True)
class Segment:
    """The net edits between two resets: `removes` first, then `adds` (N-Triples statements)."""

    #: True when a world reset comes before these edits.
    reset: bool = False
    removes: dict[tuple[str, str], None] = field(default_factory=dict)
    #: Triples to add by their (subject, predicate), in first-seen order.
    adds: dict[tuple[str, str], dict[str, None]] = field(default_factory=dict)

    def added(self) -> list[str]:
        return [line for lines in self.adds.values() for line in lines]


def net_world_edits(deltas: Iterable[WorldDelta]) -> list[Segment]:
    """The segments equivalent to applying `deltas` one after another; [] when they change nothing."""
    segments: list[Segment] = []
    current = Segment()
    for delta in deltas:
        if delta.reset:
            if current.removes or current.adds or current.reset:
                segments.append(current)
            current = Segment(reset=True)
        for subject, predicate in delta.remove:
            key = (str(subject), str(predicate))
            current.removes[key] = None
            current.adds.pop(key, None)
        for t in delta.add:
            subject, predicate = str(t.subject), str(t.predicate)
            current.adds.setdefault((subject, predicate), {})[f"{subject} {predicate} {t.object} ."] = None
    if current.removes or current.adds or current.reset:
        segments.append(current)
    return segments
