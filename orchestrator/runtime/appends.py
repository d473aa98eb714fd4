"""One tick's (or one world step's) events on several streams, written in one transaction.

`commit` is the runtime's only way to write: a tick's decisions, its TreeTicked and
the world events it caused land together or not at all, so in-memory state may
advance once it returns (DESIGN, "Runtime"). Fenced by the writer's lease.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from orchestrator.store import ANY_VERSION, EventStore, Fence, NewEvent


def commit(
    store: EventStore,
    batches: Mapping[str, Sequence[NewEvent]],
    *,
    fence: Fence | None = None,
    correlation_id: str | None = None,
    expected: Mapping[str, int] | None = None,
    command_id: str | None = None,
) -> dict[str, list[int]]:
    """Append each stream's events (in the order given, streams in the order given) atomically.

    `expected` holds the expected version of the streams that have one (optimistic
    concurrency); the others append at any version. Returns the positions per stream.
    """
    items = [
        (stream, (expected or {}).get(stream, ANY_VERSION), list(events))
        for stream, events in batches.items()
        if events
    ]
    if not items:
        return {}
    positions = store.append_batch(items, fence=fence, command_id=command_id, correlation_id=correlation_id)
    return {stream: written for (stream, _, _), written in zip(items, positions, strict=True)}


__all__ = ["commit"]
