"""Table 1's context of a failed task, computed from the order's data rather than taken from labels.

- Priority: the order's class (the policy's `high_priority_classes` are HighPriority, any
  other class LowPriority); with no class but a deadline, HighPriority when the deadline is
  close (as for TightSchedule); with neither, the priority the client stated.
- Time constraint: with a deadline, TightSchedule when the plan's estimated completion of the
  order (`energy.plan_demand` from where the robot is) leaves less slack than the policy's
  `deadline_margin`; without one, the time constraint the client stated.
Resources (Listings 1-2) are the diagnosis's part (`recovery.diagnosis`). A pure function
of the mission's state, the world model and the sim time; it records nothing.
"""

from __future__ import annotations

from typing import Any

from orchestrator.mission.context import MissionContext
from orchestrator.mission.energy import plan_demand
from orchestrator.mission.planning_world import robot_location
from orchestrator.mission.state import FAILED, PENDING, RUNNING, MissionOrder
from orchestrator.recovery.diagnosis import TaskContext

HIGH, LOW = "HighPriority", "LowPriority"
TIGHT, FLEXIBLE = "TightSchedule", "FlexibleSchedule"


def task_context(ctx: MissionContext, order: MissionOrder) -> tuple[TaskContext, dict[str, Any]]:
    """The priority and time constraint of `order`'s failed task, and the data they came from
    (empty when both are the client's stated labels)."""
    policy = ctx.policy
    evidence: dict[str, Any] = {}
    time_constraint = order.time_constraint
    tight: bool | None = None
    if order.deadline is not None:
        finish = ctx.now() + completion_seconds(ctx, order)
        slack = order.deadline - finish
        tight = slack < policy.deadline_margin
        time_constraint = TIGHT if tight else FLEXIBLE
        evidence.update(
            deadline=order.deadline,
            estimated_completion=round(finish, 3),
            slack=round(slack, 3),
            margin=policy.deadline_margin,
        )
    priority = order.priority
    if order.order_class is not None:
        priority = HIGH if order.order_class in policy.high_priority_classes else LOW
        evidence["priority_from"] = f"class {order.order_class}"
    elif tight is not None:
        priority = HIGH if tight else LOW
        evidence["priority_from"] = "deadline"
    return TaskContext(priority, time_constraint), evidence


def completion_seconds(ctx: MissionContext, order: MissionOrder) -> float:
    """Estimated sim seconds from now until the plan unloads `order`'s component at its
    destination (the whole unfinished plan when no step does)."""
    state = ctx.state
    unfinished = [s.action for s in state.steps if s.status in (PENDING, RUNNING, FAILED)]
    component = order.component or next((c for c, o in state.component_orders.items() if o == order.order_id), None)
    end = next(
        (
            i + 1
            for i, a in enumerate(unfinished)
            if a[0] == "wait_until_unload" and a[1] == order.destination and a[2] == component
        ),
        len(unfinished),
    )
    xy = ctx.world.robot_xy(state.robot) or robot_location(ctx.world, state)[1]
    return plan_demand(unfinished[:end], ctx.world, xy, ctx.energy).seconds
