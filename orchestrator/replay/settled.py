"""Count, without ticking them, the replayed ticks that provably repeat a settled tick.

Most of a mission's ticks change nothing while an action runs: the tree polls
the robot and checks the plan against the world, and the recorder folds the tick
into the next TreeTicked's `idle_ticks`. A replay re-derives those ticks too; it
skips one only when it must repeat the one before, by this argument:

A tick is a function of the tree's and the mission's state and of what it reads
from outside (the clock, the robot, the world model, the inputs fed to the
mission). Call a tick *settled* when it changed no node status, emitted no event,
wrote no blackboard entry, read neither the clock nor the world graph (only
answers the world model keeps, such as its components), and called the robot
only to poll actions still running. The engine's nodes change their memory only
along with a status change, and the nodes of `mission_registry()` (the only ones
a mission's tree is built from) change the mission's state only when they emit
an event, change status or call the robot, so a settled tick leaves the state as
it found it. The next tick then reads the same things and is settled again,
unless something it read changed in between: an input other than a world report
arrived (an order, an answer, a policy), the world model dropped a kept answer,
or a polled action reached its recorded result. Only then does the replay tick
the tree again. The skipped tick still counts: the tree's tick number and the
recorder's quiet ticks advance as if it ran, so every TreeTicked is compared
exactly as before.
"""

from __future__ import annotations

import math

from orchestrator.bt import Tree
from orchestrator.bt.recording import TickRecorder
from orchestrator.events import Event, InventoryChanged, ObservationRecorded, RobotStatusChanged, TreeTicked
from orchestrator.mission.context import MissionContext
from orchestrator.replay.recorded import RecordedAdapter

#: Inputs a mission only folds into its world model (MissionContext.observe).
_WORLD_REPORTS = (InventoryChanged, ObservationRecorded, RobotStatusChanged)


class SettledTickRecorder(TickRecorder):
    """A TickRecorder that skips the ticks that repeat a settled tick (see module docstring)."""

    def __init__(self, mission_id: str, tree: Tree, ctx: MissionContext, adapter: RecordedAdapter) -> None:
        super().__init__(mission_id, tree)
        self.ctx = ctx
        self.adapter = adapter
        self.skipped = 0
        self._settled = False
        self._dropped = -1

    def input_arrived(self, event: Event) -> None:
        """The runner is feeding `event` to the mission: unless it only changes the world, tick again."""
        if not isinstance(event, _WORLD_REPORTS):
            self._settled = False

    def skips_next(self) -> bool:
        """Whether the next tick repeats the settled one before it (so `tick` would skip it)."""
        return self._settled and self.ctx.world.answers_dropped == self._dropped and self.adapter.polls_unchanged()

    def skip_ticks(self, count: int = 1) -> None:
        """Count the next `count` ticks without running them; only when `skips_next()` holds before each."""
        self.tree.tick_count += count
        self.skipped += count
        self._quiet += count

    def tick(self) -> TreeTicked | None:
        if self.skips_next():
            self.skip_ticks()
            return None
        tree, ctx, adapter, world = self.tree, self.ctx, self.adapter, self.ctx.world
        reads, world_reads, writes, emitted = adapter.reads, world.reads, tree.writes, len(ctx.outbox)
        adapter.settles_at = math.inf
        transitions = tree.tick()
        self._settled = (
            not transitions
            and len(ctx.outbox) == emitted
            and adapter.reads == reads
            and world.reads == world_reads
            and tree.writes == writes
        )
        self._dropped = world.answers_dropped
        return self._record(transitions)

    def halt(self) -> TreeTicked | None:
        self._settled = False
        return super().halt()


__all__ = ["SettledTickRecorder"]
