"""What the runtime asks of a world: the simulator's host, or a bridge to real robots.

A world reads the robot commands the log holds (ActionStarted, a mission's HALTED cancel),
acts on them, and appends what happens (ActionAccepted, ActionEnded, poses, the world's
facts), fenced by the world's lease; its `now` is the fleet's clock while it steps.
`docs/runtime.md` has the protocol. `runtime.world_host.WorldHost` is the simulator's.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Protocol

from orchestrator.store import EventStore, Fence, RecordedEvent


class World(Protocol):
    """The fleet's world as the loop steps it."""

    #: The log position whose commands it has taken up.
    position: int
    #: Whether it took over a world the log already had (rather than starting one).
    resumed: bool

    @property
    def now(self) -> float:
        """Its sim time (the fleet's clock)."""
        ...

    def step_to(self, t: float, records: Iterable[RecordedEvent] | None = None) -> None:
        """Take up the commands among `records` (the log after `position`), go on to sim time `t`, record
        what happened."""
        ...

    def catch_up_to(self, t: float) -> None:
        """Go on to sim time `t` without new commands (missions ticked on a clock ahead of the log)."""
        ...

    def halt(self) -> None:
        """The owner stops in good order: record what the next owner needs to take over quickly."""
        ...


#: Makes the world of a worker that has just taken the world's lease (its fence).
WorldFactory = Callable[[EventStore, "Fence | None"], World]

__all__ = ["World", "WorldFactory"]
