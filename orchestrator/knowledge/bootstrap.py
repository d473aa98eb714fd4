"""Put the shipped lab world into a fresh database's `world` stream, once.

`amrorch db upgrade` and the first `amrorch sparql` call `ensure_world_loaded`,
so Listings 1 and 2 answer out of the box. It never replaces a world already
in the log: an existing `world` stream is left as it is.
"""

from __future__ import annotations

from orchestrator.errors import ConcurrencyError
from orchestrator.knowledge.world import lab_world_event
from orchestrator.store import NO_STREAM, EventStore

WORLD_STREAM = "world"
LOAD_COMMAND_ID = "world-load-lab"


def ensure_world_loaded(store: EventStore) -> int | None:
    """Append WorldLoaded(lab) to an empty `world` stream; its position, or None if it had events.

    Idempotent: the command id makes a repeated or concurrent call write nothing.
    """
    if store.stream_version(WORLD_STREAM) != NO_STREAM:
        return None
    try:
        positions = store.append(
            WORLD_STREAM,
            [lab_world_event()],
            NO_STREAM,
            LOAD_COMMAND_ID,
            correlation_id=None,
            sim_time=0.0,
        )
    except ConcurrencyError:
        return None
    return positions[0]
