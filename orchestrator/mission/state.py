"""What a running mission knows: its orders, the current plan and its steps, the recovery record.

Plain data changed only by the mission's tree nodes as they record events; the
same inputs give the same state. Ids (plans, failures, help requests) come from
counters here, never from randomness, so a replay re-derives them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from orchestrator.events import FailureDetected, HelpRequested
from orchestrator.planning import Order

PENDING, RUNNING, DONE, FAILED, SKIPPED = "pending", "running", "done", "failed", "skipped"


#: What a cancellation puts among the unplanned orders: the plan monitor fails and the way back is planned.
CANCELLED = "<cancelled>"
#: What a submitted plan puts among the unplanned orders: the plan monitor fails and the written plan goes in.
WRITTEN_PLAN = "<written plan>"


@dataclass(frozen=True, slots=True)
class MissionOrder:
    """An order as the goal gives it; `component` may be replaced by an equivalent one.

    `priority` and `time_constraint` are what the client states; `order_class` (e.g. "urgent")
    and `deadline` (sim seconds) are the data Table 1's context is computed from when given
    (`mission.task_context`). They are in the payload only when set, so older logs read the same.
    """

    order_id: str
    destination: str
    component_type: str
    component: str | None = None
    quantity: int = 1
    priority: str = "LowPriority"
    time_constraint: str = "FlexibleSchedule"
    order_class: str | None = None
    deadline: float | None = None

    @classmethod
    def from_payload(cls, payload: dict[str, Any]) -> MissionOrder:
        return cls(
            order_id=str(payload["order_id"]),
            destination=str(payload["destination"]),
            component_type=str(payload["component_type"]),
            component=payload.get("component"),
            quantity=int(payload.get("quantity", 1)),
            priority=str(payload.get("priority", "LowPriority")),
            time_constraint=str(payload.get("time_constraint", "FlexibleSchedule")),
            order_class=None if payload.get("order_class") is None else str(payload["order_class"]),
            deadline=None if payload.get("deadline") is None else float(payload["deadline"]),
        )

    def payload(self) -> dict[str, Any]:
        optional = {"order_class": self.order_class, "deadline": self.deadline}
        return self._stated() | {k: v for k, v in optional.items() if v is not None}

    def _stated(self) -> dict[str, Any]:
        return {
            "order_id": self.order_id,
            "destination": self.destination,
            "component_type": self.component_type,
            "component": self.component,
            "quantity": self.quantity,
            "priority": self.priority,
            "time_constraint": self.time_constraint,
        }

    def planning_order(self) -> Order:
        return Order(
            order_id=self.order_id,
            destination=self.destination,
            component=self.component,
            component_type=None if self.component else self.component_type,
            quantity=1 if self.component else self.quantity,
            priority=self.priority,
        )


@dataclass(slots=True)
class PlanStep:
    action: tuple[str, ...]
    status: str = PENDING

    @property
    def name(self) -> str:
        return self.action[0]


@dataclass(slots=True)
class MissionState:
    """The in-memory state of one mission (see module docstring)."""

    mission_id: str
    robot: str
    orders: dict[str, MissionOrder] = field(default_factory=dict)
    delivered: list[str] = field(default_factory=list)
    removed: list[str] = field(default_factory=list)
    plan_id: str | None = None
    steps: list[PlanStep] = field(default_factory=list)
    plans_made: int = 0
    failures: int = 0
    help_requests: int = 0
    global_recoveries: int = 0
    docked: bool = True
    carrying: list[str] = field(default_factory=list)
    current_failure: FailureDetected | None = None
    unplanned_orders: list[str] = field(default_factory=list)
    #: component -> order it serves, as the planner bound them (type orders get a component).
    component_orders: dict[str, str] = field(default_factory=dict)
    tried: dict[tuple[tuple[str, ...], str], list[str]] = field(default_factory=dict)
    unreachable: dict[str, str] = field(default_factory=dict)
    missing: set[str] = field(default_factory=set)
    #: Components the current plan will load, held in the world (`ComponentsReserved`).
    reserved: tuple[str, ...] = ()
    planning_failed: bool = False
    abort_reason: str | None = None
    #: Why an operator cancelled the mission (None: not cancelled): it plans only the way back.
    cancelled: str | None = None
    #: Sim time the operator wants the mission done by (MissionUpdated), None: none given.
    deadline: float | None = None
    #: A plan a person wrote, waiting to replace the current one: (actions, author).
    written_plan: tuple[tuple[tuple[str, ...], ...], str] | None = None
    help: HelpRequested | None = None
    #: Sim time the pending help request was made (it times out after the policy's help_timeout).
    help_since: float = 0.0
    #: An adaptation waiting for its delay to pass: (adaptation, failure id, due sim time).
    deferred: tuple[Any, str, float] | None = None
    #: A recharge under way: (target battery fraction, failure id).
    recharge: tuple[float, str] | None = None
    outcome: str | None = None
    #: Orders their client withdrew; the plan is made anew without them (`replan_reason` says why).
    withdrawn: list[str] = field(default_factory=list)
    replan_reason: str | None = None

    def next_plan_id(self) -> str:
        self.plans_made += 1
        return f"{self.mission_id}-p{self.plans_made}"

    def next_failure_id(self) -> str:
        self.failures += 1
        return f"{self.mission_id}-f{self.failures}"

    def next_help_id(self) -> str:
        self.help_requests += 1
        return f"{self.mission_id}-h{self.help_requests}"

    def withdraw(self, order_id: str, reason: str = "") -> None:
        """An open order is no longer wanted: closed, and the plan to be made anew without it."""
        if order_id not in self.orders or order_id in self.withdrawn:
            return
        closed = order_id in self.delivered or order_id in self.removed
        self.withdrawn.append(order_id)
        if not closed:
            self.removed.append(order_id)
            self.replan_reason = f"order {order_id} withdrawn" + (f" ({reason})" if reason else "")

    def serves_only_withdrawn(self, task: tuple[str, ...]) -> bool:
        """Whether the task's order (as `order_of` finds it, closed orders included) was withdrawn."""
        order_id = self._order_id_of(task)
        return order_id is not None and order_id in self.withdrawn

    def open_orders(self) -> list[MissionOrder]:
        """Orders neither delivered nor removed, in order id order."""
        closed = set(self.delivered) | set(self.removed)
        return [o for oid, o in sorted(self.orders.items()) if oid not in closed]

    def remaining_steps(self) -> list[PlanStep]:
        return [s for s in self.steps if s.status in (PENDING, RUNNING, FAILED)]

    def on_board_for(self, order: MissionOrder) -> bool:
        """Whether the robot carries a component for `order` (named by it, or bound to it by the planner)."""
        return any(c == order.component or self.component_orders.get(c) == order.order_id for c in self.carrying)

    def order_of(self, task: tuple[str, ...]) -> MissionOrder | None:
        """The open order a plan step serves.

        A load or unload serves the order of its component; a move serves the order
        of the first load or unload after it at its destination; anything else the
        order of the next step that names a component.
        """
        component = self._component_served(task)
        if component is None:
            return None
        order_id = self.component_orders.get(component)
        for order in self.open_orders():
            if order.order_id == order_id or (order_id is None and order.component == component):
                return order
        return None

    def _component_served(self, task: tuple[str, ...]) -> str | None:
        component = _component_of(task) if task else None
        if component is None and task:
            start = next((i for i, s in enumerate(self.steps) if s.action == task), 0)
            later = [s.action for s in self.steps[start + 1 :] if _component_of(s.action)]
            if task[0] == "move_base":
                at_destination = [a for a in later if a[1] == task[2]]
                later = at_destination or later
            component = _component_of(later[0]) if later else None
        return component

    def _order_id_of(self, task: tuple[str, ...]) -> str | None:
        component = self._component_served(task)
        if component is None:
            return None
        order_id = self.component_orders.get(component)
        if order_id is not None:
            return order_id
        return next((oid for oid, o in sorted(self.orders.items()) if o.component == component), None)


def _component_of(action: tuple[str, ...]) -> str | None:
    if action[0] in ("wait_until_loading", "wait_until_unload"):
        return action[2]
    return None
