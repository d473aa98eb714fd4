"""What the mission tree's nodes work with: state, world model, robot adapter, planner, rules, log.

One `MissionContext` per mission, handed to the tree as its context (no globals).
Nodes record what they decide with `emit`; the runner writes the buffered events
to the log once per tick, stamped with the tick's sim time, so a tick's decisions
land in one transaction.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from orchestrator.bt import Registry, TreeSlot
from orchestrator.events import (
    CancellationRequested,
    ComponentsReserved,
    Event,
    FailureDetected,
    InventoryChanged,
    MissionUpdated,
    ObservationRecorded,
    OperatorResponded,
    OrderAdded,
    OrderWithdrawn,
    PlanSubmitted,
    PolicyConfigured,
    RobotStatusChanged,
)
from orchestrator.knowledge.rules import RecoveryRules
from orchestrator.knowledge.world import WorldModel
from orchestrator.mission.energy import DEFAULT_ENERGY, EnergyModel
from orchestrator.mission.state import CANCELLED, WRITTEN_PLAN, MissionOrder, MissionState
from orchestrator.planning import Planner
from orchestrator.robot import ActionHandle, ActionResult, ActionStatus, RobotAdapter


@dataclass(slots=True)
class PendingEvent:
    stream_id: str
    event: Event


@dataclass
class MissionContext:
    """Everything a mission node needs; built by the runner."""

    state: MissionState
    world: WorldModel
    adapter: RobotAdapter
    planner: Planner
    rules: RecoveryRules
    policy: PolicyConfigured
    planning_time_limit: float = 60.0
    energy: EnergyModel = DEFAULT_ENERGY
    slot: TreeSlot | None = None
    registry: Registry | None = None
    handles: dict[str, ActionHandle] = field(default_factory=dict)
    outbox: list[PendingEvent] = field(default_factory=list)
    answers: dict[str, OperatorResponded] = field(default_factory=dict)
    #: The valid-plan check's last energy estimate: (start, steps, the world's locations) -> PlanDemand.
    demand_memo: tuple | None = None

    @property
    def mission_stream(self) -> str:
        return f"mission-{self.state.mission_id}"

    def now(self) -> float:
        return self.adapter.now()

    def emit(self, event: Event, stream_id: str | None = None) -> None:
        """Record a decision (mission stream by default); world-changing events also fold now."""
        self.outbox.append(PendingEvent(stream_id or self.mission_stream, event))
        if isinstance(event, (ComponentsReserved, InventoryChanged, ObservationRecorded, RobotStatusChanged)):
            self.world.apply(event)

    def poll_finished(self, path: str) -> tuple[ActionHandle, ActionResult] | None:
        """The robot's result for the action the node at `path` started, once it is done
        (the handle is then released); None while it still runs."""
        handle = self.handles[path]
        result = self.adapter.poll(handle)
        if result.status is ActionStatus.RUNNING:
            return None
        del self.handles[path]
        return handle, result

    def take_outbox(self) -> list[PendingEvent]:
        out, self.outbox = self.outbox, []
        return out

    # -- inputs the runner feeds in -------------------------------------------------

    def observe(self, event: Event) -> None:
        """An input from outside the mission (world observation, new order, operator answer)."""
        if isinstance(event, (ComponentsReserved, InventoryChanged, ObservationRecorded, RobotStatusChanged)):
            self.world.apply(event)
        if isinstance(event, OrderAdded) and event.mission_id == self.state.mission_id:
            order = MissionOrder.from_payload(event.order)
            self.state.orders[order.order_id] = order
            self.state.unplanned_orders.append(order.order_id)
        if isinstance(event, OrderWithdrawn) and event.mission_id == self.state.mission_id:
            self.state.withdraw(event.order_id, event.reason)
        if isinstance(event, OperatorResponded):
            self.answers[event.request_id] = event
        if isinstance(event, CancellationRequested) and event.mission_id == self.state.mission_id:
            state = self.state
            if state.cancelled is None:
                state.cancelled = f"cancelled by {event.operator}" + (f": {event.reason}" if event.reason else "")
                state.removed.extend(o.order_id for o in state.open_orders())
                state.unplanned_orders.append(CANCELLED)  # the plan monitor fails: a plan of the way back
        written = isinstance(event, PlanSubmitted) and event.mission_id == self.state.mission_id
        if written and self.state.cancelled is None:
            self.state.written_plan = (tuple(tuple(a) for a in event.actions), event.author)
            self.state.unplanned_orders.append(WRITTEN_PLAN)
        if isinstance(event, MissionUpdated) and event.mission_id == self.state.mission_id:
            state = self.state
            if event.priority is not None:
                for order in state.open_orders():
                    state.orders[order.order_id] = dataclasses.replace(order, priority=event.priority)
            if event.deadline is not None:
                state.deadline = event.deadline

    def fail(
        self, source: str, task: tuple[str, ...], symptom: str, kind: str | None, detail: str = ""
    ) -> FailureDetected:
        """Record a detected failure and make it the one the next Replanning handles."""
        failure = FailureDetected(
            mission_id=self.state.mission_id,
            failure_id=self.state.next_failure_id(),
            source=source,
            task=task,
            symptom=symptom,
            failure_kind=kind,
            detail=detail,
        )
        self.emit(failure)
        self.state.current_failure = failure
        return failure
