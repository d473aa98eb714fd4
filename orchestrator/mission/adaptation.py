"""Replanning (Fig. 2): diagnose the failure, choose the strategy by the ontology's rules, adapt.

`decide_recovery` is the decision: FailureDiagnosed, then RecoveryDecided with
the rule that fired, trying the next rule while a chosen strategy cannot apply
(no equivalent component, an order later tasks depend on). What it decides comes
back as an `Adaptation` the Replanning node carries out: plan anew, resume with
a repaired plan, recharge at the dock and plan anew, wait for a human, or give up.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

from orchestrator import fmath
from orchestrator.errors import ConfigurationError
from orchestrator.events import FailureDetected, HelpRequested, RecoveryDecided
from orchestrator.mission.context import MissionContext
from orchestrator.mission.energy import DOCKING_STATION, plan_demand
from orchestrator.mission.plan_nodes import apply_success
from orchestrator.mission.planning_world import robot_location
from orchestrator.mission.state import DONE, FAILED, PENDING, MissionOrder
from orchestrator.mission.state import RUNNING as STEP_RUNNING
from orchestrator.mission.task_context import task_context
from orchestrator.recovery.diagnosis import TaskContext, diagnose
from orchestrator.recovery.equivalent import EquivalentTask, find_equivalent
from orchestrator.vocabulary import BLOCKED_BY_MOVABLE

REPEAT, EQUIVALENT, REMOVE, IGNORE, HELP, RECHARGE = (
    "RepeatLastAction",
    "ChangeForEquivalentTask",
    "RemoveFailureTask",
    "IgnoreFailure",
    "CallHelp",
    "RechargeAtDock",
)
LOW_BATTERY = "LowBattery"
PATH_PLANNING_PROBLEM = "PathPlanningProblem"
OBJECT_NOT_FOUND = "ObjectNotFound"
HELP_OPTIONS = ("confirm", "retry", "partial", "change_destination", "abort")


@dataclass(frozen=True, slots=True)
class Adaptation:
    """What Replanning does next: `replan` from the world, `resume` with `actions`, `recharge` at the
    dock to `details["target"]` then replan, `wait` for help, `fail`."""

    kind: str
    reason: str
    actions: tuple[tuple[str, ...], ...] = ()
    details: dict[str, Any] = field(default_factory=dict)
    #: Sim seconds to wait before carrying it out (RepeatLastAction lets a temporary issue pass).
    delay: float = 0.0


def _remaining(ctx: MissionContext, failed: tuple[str, ...], *, include_failed: bool) -> tuple[tuple[str, ...], ...]:
    """The plan's unfinished steps in order, with or without the failed task."""
    out: list[tuple[str, ...]] = []
    dropped = False
    for step in ctx.state.steps:
        if step.status not in (PENDING, FAILED):
            continue
        if step.action == failed and not dropped:
            dropped = True
            if not include_failed:
                continue
        out.append(step.action)
    return tuple(out)


def _equivalent(ctx: MissionContext, failure: FailureDetected, order: MissionOrder | None) -> EquivalentTask | None:
    """Listings 1-2 and Eq. (1)-(2c) for the order's component type: whether the resources are
    available (Table 1) whatever the narrative, and where ChangeForEquivalentTask would fetch."""
    if order is None:
        return None
    _, xy = robot_location(ctx.world, ctx.state)
    task = failure.task
    looked_at = task[1] if len(task) > 2 and task[0] == "wait_until_loading" and task[1] else None
    # A component another mission holds, or another robot carries, was taken, not missed: its location
    # may have others.
    taken = looked_at is not None and _taken(ctx, task[2])
    return find_equivalent(
        ctx.world,
        order.component_type,
        order.quantity,
        xy,
        not_found_at=looked_at if failure.failure_kind == OBJECT_NOT_FOUND and not taken else None,
        ordering_location=order.destination,
        unavailable=ctx.state.unreachable,
        exclude_components=frozenset(ctx.state.missing) | ctx.world.reserved_by_others(ctx.state.mission_id),
    )


def _taken(ctx: MissionContext, component: str) -> bool:
    """Whether another mission holds `component` (reserved first) or a robot other than this one carries it."""
    if component in ctx.world.reserved_by_others(ctx.state.mission_id):
        return True
    known = ctx.world.component_or_none(component)
    return out_of_reach(ctx, known.location if known is not None else None)


def out_of_reach(ctx: MissionContext, where: str | None) -> bool:
    """Whether a component at `where` is on something other than a place or this mission's robot (another
    robot carries it)."""
    return where is not None and where != ctx.state.robot and where not in {loc.name for loc in ctx.world.locations()}


def learn_from(ctx: MissionContext, failure: FailureDetected) -> None:
    """What the failure tells about the world: a component missing, a location cut off."""
    state = ctx.state
    task = failure.task
    if failure.failure_kind == OBJECT_NOT_FOUND and task and task[0] == "wait_until_loading":
        state.missing.add(task[2])
    if failure.failure_kind == PATH_PLANNING_PROBLEM and task and task[0] == "move_base" and not _movable(failure):
        state.unreachable[task[2]] = f"cut off: no path from {task[1]} to {task[2]}"


def _movable(failure: FailureDetected) -> bool:
    """Whether a robot or a person was in the way: it moves on, so the place is not cut off."""
    return failure.detail.startswith(BLOCKED_BY_MOVABLE)


def decide_recovery(ctx: MissionContext, failure: FailureDetected) -> Adaptation:
    """Diagnose `failure`, record the diagnosis and the decision, and say how to adapt."""
    state = ctx.state
    learn_from(ctx, failure)
    order = state.order_of(failure.task)
    context, evidence = task_context(ctx, order) if order else (TaskContext(), {})
    equivalent = _equivalent(ctx, failure, order)
    available = None if equivalent is None else equivalent.component is not None
    irrelevant = order is None and state.serves_only_withdrawn(tuple(failure.task))
    diagnosis = diagnose(failure, context, equivalent_available=available, irrelevant=irrelevant)
    ctx.emit(diagnosis)
    key = (tuple(failure.task), diagnosis.failure_class)
    tried = state.tried.setdefault(key, [])
    skipped: dict[str, str] = {}
    while True:
        rule = ctx.rules.select(
            diagnosis.narrative,
            diagnosis.priority,
            diagnosis.time_constraint,
            diagnosis.resources,
            frozenset(tried) | frozenset(skipped),
        )
        adaptation = _apply(ctx, rule.strategy, failure, order, equivalent)
        if adaptation is not None or rule.strategy == HELP:
            break
        skipped[rule.strategy] = "does not apply here"
    tried.append(rule.strategy)
    details: dict[str, Any] = {"reason": rule.reason, "table": rule.table}
    if equivalent is not None:
        details["equivalent"] = equivalent.as_dict()
    if evidence:
        details["context"] = evidence
    details.update(adaptation.details if adaptation else {})
    if skipped:
        details["not_applicable"] = skipped
    ctx.emit(
        RecoveryDecided(
            mission_id=state.mission_id,
            failure_id=failure.failure_id,
            strategy=rule.strategy,
            rule=rule.rule_id,
            excluded_strategies=tuple(sorted(set(tried[:-1]) | set(skipped))),
            details=details,
        )
    )
    if rule.strategy == HELP:
        return request_help(ctx, failure, f"{diagnosis.failure_class}: {failure.symptom}")
    assert adaptation is not None
    return adaptation


def _apply(
    ctx: MissionContext,
    strategy: str,
    failure: FailureDetected,
    order: MissionOrder | None,
    equivalent: EquivalentTask | None,
) -> Adaptation | None:
    """The adaptation a strategy makes, or None when it cannot apply to this failure."""
    state = ctx.state
    task = tuple(failure.task)
    if strategy == REPEAT:
        if not task:
            return None
        return Adaptation(
            "resume", f"repeat {task[0]}", _remaining(ctx, task, include_failed=True), delay=ctx.policy.repeat_delay
        )
    if strategy == IGNORE:
        if state.replan_reason is not None:  # the rest of the plan serves a withdrawn order: plan anew
            return Adaptation("replan", f"ignore the failed {task[0] if task else 'task'}; {state.replan_reason}")
        return Adaptation(
            "resume", f"ignore the failed {task[0] if task else 'task'}", _remaining(ctx, task, include_failed=False)
        )
    if strategy == REMOVE:
        if order is None or state.on_board_for(order):
            return None
        state.removed.append(order.order_id)
        return Adaptation("replan", f"order {order.order_id} removed", details={"removed_order": order.order_id})
    if strategy == RECHARGE:
        if failure.failure_kind != LOW_BATTERY:
            return None
        return recharge_plan(ctx, task)
    if strategy == EQUIVALENT:
        if order is None or equivalent is None or equivalent.component is None or state.on_board_for(order):
            return None  # nothing to fetch instead, or the order's component is already on board
        state.orders[order.order_id] = replace(order, component=equivalent.component)
        return Adaptation(
            "replan",
            f"{order.component_type} for {order.order_id} from {equivalent.location} ({equivalent.component})",
            details={"chosen": equivalent.location, "unreachable": dict(state.unreachable)},
        )
    return None


def recharge_plan(ctx: MissionContext, task: tuple[str, ...]) -> Adaptation:
    """RechargeAtDock: charge until the rest of the plan, started again from the dock, and twice the
    policy's reserve are in the battery (the simulator's energy model says how long that takes)."""
    state = ctx.state
    rest = [s.action for s in state.steps if s.status in (PENDING, FAILED, STEP_RUNNING) and s.name != "undock"]
    dock = ctx.world.coordinates(_dock_of(ctx))
    demand = plan_demand((("undock", state.robot), *rest), ctx.world, dock, ctx.energy)
    target = min(1.0, round(demand.energy + 2 * ctx.policy.battery_reserve, 6))
    level = ctx.world.battery(state.robot)
    return Adaptation(
        "recharge",
        f"recharge at the dock to {target:.3f}",
        details={"battery": level, "target": target, "plan_energy": round(demand.energy, 6)},
    )


def _dock_of(ctx: MissionContext) -> str:
    """The docking station nearest the robot (the simulator's dock action drives to it)."""
    _, (x, y) = robot_location(ctx.world, ctx.state)
    docks = [loc for loc in ctx.world.locations() if loc.kind == DOCKING_STATION]
    if not docks:
        raise ConfigurationError("the world model has no docking station to recharge at")
    return min(docks, key=lambda loc: (fmath.hypot(loc.x - x, loc.y - y), loc.name)).name


def request_help(ctx: MissionContext, failure: FailureDetected | None, reason: str) -> Adaptation:
    """CallHelp: a request a human answers through the CLI or API; the mission waits for it."""
    state = ctx.state
    request = HelpRequested(state.mission_id, state.next_help_id(), reason, HELP_OPTIONS)
    ctx.emit(request)
    state.help = request
    state.help_since = ctx.now()
    return Adaptation("wait", reason, details={"request_id": request.request_id})


def apply_answer(ctx: MissionContext, answer) -> Adaptation:
    """Carry on with the human's fix (Fig. 14's actions)."""
    state = ctx.state
    failure = state.current_failure
    task = tuple(failure.task) if failure else ()
    order = state.order_of(task) if task else None
    state.help = None
    if answer.action == "abort":
        state.abort_reason = f"operator {answer.operator} aborted the mission ({answer.note or 'no note'})"
        return Adaptation("fail", state.abort_reason)
    if answer.action == "confirm":
        if task:
            for step in state.steps:
                if step.action == task and step.status in (FAILED, PENDING):
                    step.status = DONE
                    break
            apply_success(ctx, task)
        return Adaptation(
            "resume",
            f"operator {answer.operator} did {task[0] if task else 'the task'}",
            _remaining(ctx, task, include_failed=False),
        )
    if answer.action == "retry":
        return Adaptation(
            "resume",
            "operator asked to retry",
            _remaining(ctx, task, include_failed=True),
            delay=ctx.policy.repeat_delay,
        )
    if order is not None and answer.action == "partial" and answer.quantity:
        # The operator gives part of the order. When the named component was not found
        # where the plan loads it, any component of its type will do (the operator's screen
        # asks for a quantity of parts, not for that box), else a replan could not fetch it.
        lost = failure is not None and failure.failure_kind == "ObjectNotFound" and order.component in task
        state.orders[order.order_id] = replace(
            order, quantity=int(answer.quantity), component=None if lost else order.component
        )
    if order is not None and answer.action == "change_destination" and answer.destination:
        state.orders[order.order_id] = replace(order, destination=answer.destination)
    return Adaptation("replan", f"operator {answer.operator}: {answer.action}")
