"""One mission's main tree, ticked against the log: inputs folded by position, decisions written together.

`fold(records)` takes in the log after the position the mission has seen: the
world's facts (world stream), its robot's reports (ActionAccepted, ActionEnded,
poses), and what arrives for the mission itself (orders, answers, a new policy);
its own decisions, already applied when it made them, are passed over. `tick(now)`
ticks the tree once at sim time `now` and returns what to write: the tick's
decisions and, when the tick changed a status, decided something or took in an
input (a pose report aside), a TreeTicked that records `inputs_through`, the
position it had folded to. Any other tick changed nothing and is only counted.
So the mission's state is a fold of the log: re-running each recorded tick at its
sim time after folding the log to its `inputs_through` re-creates it exactly
(`orchestrator.runtime.fold`), which is how a worker takes a mission over and how
replay verifies one. The driver writes nothing itself and reads no clock.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

from orchestrator.bt import Blackboard, Tree, TreeSlot, load_tree_file
from orchestrator.bt.tree import as_event_transitions
from orchestrator.errors import ConfigurationError
from orchestrator.events import (
    ComponentsReserved,
    Event,
    MissionAborted,
    ObservationRecorded,
    OperatorResponded,
    PolicyConfigured,
    TreeTicked,
)
from orchestrator.knowledge.rules import RecoveryRules
from orchestrator.knowledge.world import WorldModel
from orchestrator.mission.context import MissionContext, PendingEvent
from orchestrator.mission.nodes import release_reservations, shared_mission_registry
from orchestrator.mission.state import MissionOrder, MissionState
from orchestrator.planning import Planner
from orchestrator.planning.tiered import OptimalFirst
from orchestrator.resources import data_path
from orchestrator.runtime.bus import LoggedRobot
from orchestrator.store import RecordedEvent
from orchestrator.vocabulary import WORLD_STREAM, is_input, mission_stream, robot_stream

MAIN_TREE = ("trees", "main.xml")


@dataclass(slots=True)
class TickOutput:
    """What one tick leaves to write: decisions (stream, event) and its TreeTicked, if it is recorded."""

    decisions: list[PendingEvent] = field(default_factory=list)
    ticked: TreeTicked | None = None
    finished: bool = False

    @property
    def empty(self) -> bool:
        return not self.decisions and self.ticked is None

    def batches(self, mission_stream: str) -> list[tuple[str, list[Event]]]:
        """The tick's events by stream, in the order they are written: other streams first (each in
        decision order), then the mission's own stream ending with the TreeTicked, so the tick's
        record closes its transaction in the log (`runtime.fold` reads a tick up to it)."""
        by_stream: dict[str, list[Event]] = {}
        for pending in self.decisions:
            if pending.stream_id != mission_stream:
                by_stream.setdefault(pending.stream_id, []).append(pending.event)
        own = [p.event for p in self.decisions if p.stream_id == mission_stream]
        if self.ticked is not None:
            own.append(self.ticked)
        out = list(by_stream.items())
        if own:
            out.append((mission_stream, own))
        return out


class MissionDriver:
    """Drives one mission of one robot against the log (see module docstring)."""

    def __init__(
        self,
        *,
        mission_id: str,
        robot: str,
        orders: Sequence[MissionOrder],
        policy: PolicyConfigured,
        world: WorldModel,
        position: int,
        started_at: float,
        planner: Planner | None = None,
        rules: RecoveryRules | None = None,
        tree_file: str | None = None,
    ) -> None:
        self.mission_id = mission_id
        self.robot = robot
        self.policy = policy
        self.position = position
        #: Sim time of the mission's first tick, from which its `policy.max_sim_time` runs.
        self.started_at = started_at
        self._now = started_at
        self.robot_link = LoggedRobot(mission_id, robot, self.now, lambda: {loc.name for loc in world.locations()})
        self.ctx = MissionContext(
            # A robot can start a mission carrying what an earlier mission left on it (aborted after a load).
            state=MissionState(
                mission_id=mission_id,
                robot=robot,
                docked=world.robot(robot).docked,
                carrying=list(world.carried_by(robot)),
            ),
            world=world,
            adapter=self.robot_link,
            planner=planner or OptimalFirst(),
            rules=rules or RecoveryRules.load(),
            policy=policy,
            registry=shared_mission_registry(),
        )
        for order in orders:
            self.ctx.state.orders[order.order_id] = order
        self.tree = self._load_tree(tree_file)
        self.stream = mission_stream(mission_id)
        self._robot_stream = robot_stream(robot)
        self._took_input = False
        self._quiet = 0
        self.finished = False
        #: Ticks run (recorded or counted), for the result.
        self.ticks = 0

    def _load_tree(self, tree_file: str | None) -> Tree:
        board = Blackboard(policy_entries(self.policy))
        path = tree_file or str(data_path("domains", *MAIN_TREE))
        tree = load_tree_file(path, self.ctx.registry, blackboard=board, context=self.ctx, clock=self.now)
        slots = [n for n in tree.nodes() if isinstance(n, TreeSlot)]
        if len(slots) != 1:
            raise ConfigurationError(f"{path}: the main tree needs exactly one ExecutePlan node, has {len(slots)}")
        self.ctx.slot = slots[0]
        return tree

    # -- the clock -----------------------------------------------------------------------

    def now(self) -> float:
        return self._now

    # -- inputs ------------------------------------------------------------------------

    def fold(self, records: Iterable[RecordedEvent]) -> None:
        """Take in the log records after `position` (in position order) that concern this mission."""
        for record in records:
            if record.position <= self.position:
                continue
            self.position = record.position
            event = record.event
            if event is None:
                continue
            if record.correlation_id == self.mission_id and not is_input(record.event_type):
                # Its own decision, applied when it was made; a reservation again, now with its place in the
                # log (of two missions holding one component, the earlier reservation keeps it).
                if isinstance(event, ComponentsReserved):
                    self.ctx.world.apply(event, record.position)
                continue
            self._fold_one(record.stream_id, event, record.position, record.sim_time)

    def fold_mission_inputs(self, records: Iterable[RecordedEvent]) -> None:
        """Take in what arrived on the mission's own stream before its world was folded (orders, answers
        between the goal and the first tick); the world and robot streams are already in its world model."""
        for record in records:
            if record.stream_id == self.stream and record.event is not None and is_input(record.event_type):
                self._fold_one(record.stream_id, record.event, record.position, record.sim_time)

    def set_counters(self, tick_count: int, quiet: int) -> None:
        """Set the tick counters a fold skips over (the ticks the log only counts changed nothing)."""
        self.tree.tick_count = tick_count
        self._quiet = quiet

    def carry_on_at(self, now: float, tick_period: float) -> None:
        """Count the quiet ticks a previous driver ran between this one's last tick and `now`.

        A mission taken over goes on at `now`; the ticks its last driver ran since the last
        recorded one changed nothing and left no record, so they are counted from the tick
        period, as that driver would have (the tick numbers in the log run on as one series).
        """
        missed = round((now - self._now) / tick_period) - 1
        if missed > 0:
            self.tree.tick_count += missed
            self._quiet += missed

    def _fold_one(self, stream_id: str, event: Event, position: int, sim_time: float | None) -> None:
        ctx = self.ctx
        if stream_id == WORLD_STREAM:
            ctx.world.apply(event, position)
            if isinstance(event, OperatorResponded):  # logs before answers went to the mission's stream
                ctx.observe(event)
            self._took_input = True
        elif stream_id == self._robot_stream:
            ctx.world.apply(event, position)
            self.robot_link.observe(event, sim_time)
            # A pose report decides nothing by itself; a tick that plans reads it through the world model.
            self._took_input = self._took_input or not _pose(event)
        elif stream_id == self.stream:
            if isinstance(event, PolicyConfigured):
                self._configure(event)
            else:
                ctx.observe(event)
            self._took_input = True

    def _configure(self, policy: PolicyConfigured) -> None:
        """A new policy arrived: it holds from now on (retry counts at their next fresh start)."""
        self.policy = self.ctx.policy = policy
        for key, value in policy_entries(policy).items():
            self.tree.blackboard.set(key, value)

    # -- one tick ----------------------------------------------------------------------

    def tick(self, now: float) -> TickOutput:
        """Tick the tree once at sim time `now` (see module docstring)."""
        if self.finished:
            return TickOutput(finished=True)
        self._now = now
        if self.ticks == 0 and self.tree.tick_count == 0:
            # The limit runs from the first tick, the time a replay reads off the log (a worker that
            # does not own the world may start a driver at a clock reading a little before it).
            self.started_at = now
        transitions = self.tree.tick()
        self.ticks += 1
        out = TickOutput(self.ctx.take_outbox())
        state = self.ctx.state
        done = self.tree.status.name in ("SUCCESS", "FAILURE")
        limit = self.policy.max_sim_time
        if not done and now - self.started_at >= limit - 1e-9:
            transitions += self.tree.halt()
            release_reservations(self.ctx)
            self.ctx.emit(MissionAborted(state.mission_id, f"sim time limit {limit:.0f} s reached"))
            state.outcome = "aborted"
            out.decisions += self.ctx.take_outbox()
            done = True
        if transitions or out.decisions or self._took_input or done:
            out.ticked = TreeTicked(
                self.mission_id, self.tree.tick_count, self._quiet, as_event_transitions(transitions), self.position
            )
            self._quiet = 0
            self._took_input = False
        else:
            self._quiet += 1
        if done:
            self.finished = out.finished = True
        return out

    @property
    def outcome(self) -> str | None:
        """'completed' or 'aborted' once finished, else None."""
        return self.ctx.state.outcome


def policy_entries(policy: PolicyConfigured) -> dict[str, int]:
    """The main tree's blackboard entries a policy sets."""
    return {
        "planning_attempts": policy.planning_attempts,
        "replanning_attempts": policy.replanning_attempts,
        "global_recovery_attempts": policy.global_recovery_attempts,
    }


def _pose(event: Event) -> bool:
    return isinstance(event, ObservationRecorded) and event.kind == "pose"


__all__ = ["MAIN_TREE", "MissionDriver", "TickOutput", "policy_entries"]
