"""Drive one mission: the main tree ticked in lockstep with a stepped robot adapter, all of it logged.

Each tick: the inputs that arrived (scheduled orders and world reports, the
simulator's observations, operator answers from the log) are appended and folded
first; then the tree ticks; then the tick's decisions and its TreeTicked event
are appended in one transaction; then the adapter advances one tick period.
Inputs always enter the log before a decision uses them (DESIGN "Determinism
contract"), so the same seed and scenario give the same log, `recorded_at` aside.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

from orchestrator.bt import Blackboard, Tree, TreeSlot, load_tree_file
from orchestrator.bt.recording import TickRecorder
from orchestrator.errors import ConfigurationError
from orchestrator.events import (
    Event,
    GoalAccepted,
    InventoryChanged,
    MissionAborted,
    MissionHalted,
    ObservationRecorded,
    OperatorResponded,
    PolicyConfigured,
)
from orchestrator.knowledge.bootstrap import ensure_world_loaded
from orchestrator.knowledge.rules import RecoveryRules
from orchestrator.knowledge.world import WorldModel
from orchestrator.mission.context import WORLD_STREAM, MissionContext, PendingEvent
from orchestrator.mission.nodes import mission_registry
from orchestrator.mission.state import MissionOrder, MissionState
from orchestrator.planning import Planner
from orchestrator.planning.tiered import OptimalFirst
from orchestrator.resources import data_path
from orchestrator.robot import SteppedAdapter
from orchestrator.store import ANY_VERSION, EventStore, NewEvent

MAIN_TREE = ("trees", "main.xml")


@dataclass(frozen=True, slots=True)
class ScheduledInput:
    """An input that arrives at sim time `at` (a new order, a stock report, an operator's answer)."""

    at: float
    stream_id: str
    event: Event


#: Reacts to a recorded event with inputs to come (a scripted operator, a scripted order).
Responder = Callable[[Event, float], Iterable[ScheduledInput]]


@dataclass(slots=True)
class MissionResult:
    mission_id: str
    outcome: str
    delivered: tuple[str, ...]
    sim_time: float
    ticks: int
    wall_seconds: float


class MissionRunner:
    """Runs one mission of one robot to completion or abort (see module docstring)."""

    def __init__(
        self,
        store: EventStore,
        adapter: SteppedAdapter,
        *,
        mission_id: str,
        robot: str,
        orders: Sequence[MissionOrder],
        policy: PolicyConfigured | None = None,
        planner: Planner | None = None,
        rules: RecoveryRules | None = None,
        inputs: Iterable[ScheduledInput] = (),
        responders: Iterable[Responder] = (),
        max_sim_time: float = 1800.0,
        tree_file: str | None = None,
        world: WorldModel | None = None,
        halts: Iterable[tuple[float, MissionHalted]] = (),
    ) -> None:
        self.store = store
        self.adapter = adapter
        self.policy = policy or PolicyConfigured()
        self.inputs = sorted(inputs, key=lambda i: i.at)
        #: Recorded halts (sim time, marker) a re-run repeats where they happened (resume, replay).
        self.halts = sorted(halts, key=lambda h: h[0])
        self.responders = tuple(responders)
        self.max_sim_time = max_sim_time
        self.orders = tuple(orders)
        if world is None:  # a replay passes the world it folded from the log being verified
            ensure_world_loaded(store)
            world = WorldModel.from_store(store)
        self.ctx = MissionContext(
            state=MissionState(mission_id=mission_id, robot=robot, docked=world.robot(robot).docked),
            world=world,
            adapter=adapter,
            planner=planner or OptimalFirst(),
            rules=rules or RecoveryRules.load(),
            policy=self.policy,
            registry=mission_registry(),
        )
        self.tree = self._load_tree(tree_file)
        self.recorder = TickRecorder(mission_id, self.tree)
        self._versions: dict[str, int] = {self.ctx.mission_stream: store.stream_version(self.ctx.mission_stream)}
        self._world_seen = store.stream_version(WORLD_STREAM)
        self.ticks = 0
        self.finished = False
        #: Sim time at start(); `max_sim_time` counts from here (an adapter may carry on from a mission before).
        self.started_at = adapter.now()

    def _load_tree(self, tree_file: str | None) -> Tree:
        board = Blackboard(_policy_entries(self.policy))
        path = tree_file or str(data_path("domains", *MAIN_TREE))
        tree = load_tree_file(path, self.ctx.registry, blackboard=board, context=self.ctx, clock=self.adapter.now)
        slots = [n for n in tree.nodes() if isinstance(n, TreeSlot)]
        if len(slots) != 1:
            raise ConfigurationError(f"{path}: the main tree needs exactly one ExecutePlan node, has {len(slots)}")
        self.ctx.slot = slots[0]
        return tree

    # -- the loop ---------------------------------------------------------------------

    def run(self) -> MissionResult:
        """Tick until the mission completes or aborts; returns how it ended."""
        started = time.perf_counter()
        self.start()
        while not self.step():
            self._skip_settled()
        return self.result(time.perf_counter() - started)

    def start(self, *, announce: bool = True) -> None:
        """Record the policy and the goal (unless `announce=False`: they are in the log already)."""
        ctx, state = self.ctx, self.ctx.state
        if announce:
            self._append(
                ctx.mission_stream,
                [
                    self.policy,
                    GoalAccepted(state.mission_id, state.robot, tuple(o.payload() for o in self.orders)),
                ],
            )
        for order in self.orders:
            state.orders[order.order_id] = order
        self.ticks = 0
        self.finished = False
        self.started_at = self.adapter.now()

    def step(self) -> bool:
        """One tick: inputs in, tree ticked, decisions written, adapter advanced. True once finished.

        Every append of a tick completes before it returns, so a caller may stop between
        steps without leaving a tick half-written.
        """
        ctx, state = self.ctx, self.ctx.state
        while self.halts and self.halts[0][0] <= self.adapter.now() + 1e-9:
            _, marker = self.halts.pop(0)
            self.halt(marker.worker_id, marker.reason)
            self.finished = False
        self._take_inputs()
        ticked = self.recorder.tick()
        self.ticks += 1
        self._write(ctx.take_outbox(), ticked)
        if self.tree.status.name in ("SUCCESS", "FAILURE"):
            return self._finish()
        if self.adapter.now() - self.started_at >= self.max_sim_time:
            self._write([], self.recorder.halt())
            ctx.emit(MissionAborted(state.mission_id, f"sim time limit {self.max_sim_time:.0f} s reached"))
            state.outcome = "aborted"
            self._write(ctx.take_outbox(), None)
            return self._finish()
        self.adapter.advance(self.policy.tick_period)
        return False

    def _skip_settled(self) -> None:
        """Count, in one go, the ticks the recorder can count without ticking (a replay's
        SettledTickRecorder: `skips_next`), each as `step` would: inputs due taken, the clock
        advanced by one tick period. Stops before any tick `step` must run in full: a halt or a
        pending help request, a tick the recorder cannot skip (its inputs are then already in),
        or the sim time limit.
        """
        skips_next = getattr(self.recorder, "skips_next", None)
        if skips_next is None:
            return
        adapter, state, halts, inputs = self.adapter, self.ctx.state, self.halts, self.inputs
        skip_ticks, limit, period = self.recorder.skip_ticks, self.max_sim_time, self.policy.tick_period
        started = self.started_at
        while True:
            now = adapter.now()
            if (halts and halts[0][0] <= now + 1e-9) or state.help is not None:
                return
            if inputs and inputs[0].at <= now + 1e-9:
                self._take_inputs()
            if not skips_next() or now - started >= limit or self.policy.tick_period != period:
                return
            # Until the next input or halt is due, nothing but the clock changes what the tests above say.
            due = min(inputs[0].at if inputs else math.inf, halts[0][0] if halts else math.inf)
            count = 0
            while True:
                count += 1
                adapter.advance(period)
                now = adapter.now()
                if due <= now + 1e-9 or now - started >= limit or not skips_next():
                    break
            skip_ticks(count)
            self.ticks += count

    def _finish(self) -> bool:
        self._write(self.ctx.take_outbox(), self.recorder.flush())
        self.finished = True
        return True

    def halt(self, worker_id: str = "", reason: str = "shutdown") -> None:
        """Stop an unfinished mission between ticks: halt the tree and record the halt.

        Writes what the halted nodes decided, a MissionHalted and the halt's TreeTicked (with
        any pending quiet ticks) in one batch, and no outcome: the mission stays unfinished in the log, for whoever
        resumes it (a re-run repeats the halt at its sim time: `halts`).
        """
        if self.finished:
            return
        ticked = self.recorder.halt() or self.recorder.flush()  # halted actions record their end
        self.ctx.emit(MissionHalted(self.ctx.state.mission_id, worker_id, reason))
        self._write(self.ctx.take_outbox(), ticked)
        self.finished = True

    def result(self, wall_seconds: float = 0.0) -> MissionResult:
        """How the mission ended (or stands, if halted)."""
        state = self.ctx.state
        return MissionResult(
            state.mission_id,
            state.outcome or "aborted",
            tuple(sorted(state.delivered)),
            self.adapter.now(),
            self.ticks,
            wall_seconds,
        )

    def _take_inputs(self) -> None:
        now = self.adapter.now()
        arrived: list[tuple[str, Event]] = []
        while self.inputs and self.inputs[0].at <= now + 1e-9:
            item = self.inputs.pop(0)
            arrived.append((item.stream_id, item.event))
        arrived += observation_events(self.adapter)
        for stream_id, event in arrived:
            self._append(stream_id, [event])
            if isinstance(event, PolicyConfigured) and stream_id == self.ctx.mission_stream:
                self._configure(event)
            self.ctx.observe(event)
        if self.ctx.state.help is None:
            return  # answers only matter to a pending help request: no log query on other ticks
        for recorded in self.store.read_stream(WORLD_STREAM, self._world_seen + 1):
            self._world_seen = recorded.stream_version
            if isinstance(recorded.event, OperatorResponded):
                self.ctx.observe(recorded.event)

    def _configure(self, policy: PolicyConfigured) -> None:
        """A new policy arrived as an input: it holds from now on (retry counts at their next fresh start)."""
        self.policy = self.ctx.policy = policy
        for key, value in _policy_entries(policy).items():
            self.tree.blackboard.set(key, value)

    def _write(self, decisions: list[PendingEvent], ticked: Event | None) -> None:
        batches: dict[str, list[Event]] = {}
        now = self.adapter.now()
        for pending in decisions:
            batches.setdefault(pending.stream_id, []).append(pending.event)
            for responder in self.responders:
                self.inputs.extend(responder(pending.event, now))
        if self.responders:
            self.inputs.sort(key=lambda i: i.at)
        if ticked is not None:
            batches.setdefault(self.ctx.mission_stream, []).append(ticked)
        for stream_id, events in batches.items():
            self._append(stream_id, events)

    def _append(self, stream_id: str, events: list[Event]) -> None:
        if not events:
            return
        now = self.adapter.now()
        expected = self._versions.get(stream_id, ANY_VERSION)
        self.store.append(
            stream_id, [NewEvent(e, sim_time=now) for e in events], expected, correlation_id=self.ctx.state.mission_id
        )
        if stream_id in self._versions:
            self._versions[stream_id] = expected + len(events)
        if stream_id == WORLD_STREAM:
            self._world_seen = self.store.stream_version(WORLD_STREAM)


def _policy_entries(policy: PolicyConfigured) -> dict[str, int]:
    """The main tree's blackboard entries a policy sets."""
    return {
        "planning_attempts": policy.planning_attempts,
        "replanning_attempts": policy.replanning_attempts,
        "global_recovery_attempts": policy.global_recovery_attempts,
    }


def observation_events(adapter) -> list[tuple[str, Event]]:
    """The simulator's reports since the last call as log events (stream, event)."""
    if not hasattr(adapter, "observations"):
        return []
    out: list[tuple[str, Event]] = []
    for record in adapter.observations():
        data = dict(record.data)
        if record.kind == "inventory":
            out.append(
                (
                    WORLD_STREAM,
                    InventoryChanged(
                        component=data["component"],
                        component_type=data["type"],
                        location=data.get("location"),
                        previous_location=data.get("previous"),
                    ),
                )
            )
        elif record.kind == "pose":
            out.append((f"robot-{data['robot']}", ObservationRecorded("sim", "pose", data)))
        else:
            out.append((WORLD_STREAM, ObservationRecorded("sim", record.kind, data)))
    return out


__all__ = ["MissionResult", "MissionRunner", "Responder", "ScheduledInput", "observation_events"]
