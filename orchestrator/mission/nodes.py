"""The nodes of the main tree (Fig. 2): goal, planning, dispatch, monitoring, replanning, global recovery.

`mission_registry()` registers them, the plan's action nodes and PlanFeasible, so
`domains/trees/main.xml` (which users may edit) loads against it. Every node
works on the tree's MissionContext and records what it decides as events.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

from orchestrator.bt import FAILURE, RUNNING, SUCCESS, Registry, Status, TreeSlot, load_root
from orchestrator.errors import PlanningError
from orchestrator.events import (
    ActionFinished,
    ActionStarted,
    ComponentsReserved,
    GlobalRecoveryPerformed,
    HelpRequested,
    HelpTimedOut,
    MissionAborted,
    MissionCancelled,
    MissionCompleted,
    PlanAdapted,
    PlannerCrashed,
    PlanNotFound,
    PlanProduced,
    RobotStatusChanged,
    TreeDispatched,
)
from orchestrator.mission import adaptation as adapt
from orchestrator.mission import recharge
from orchestrator.mission.context import MissionContext
from orchestrator.mission.plan_nodes import (
    action_halted,
    action_running,
    action_start,
    infeasibility,
    plan_feasible,
)
from orchestrator.mission.planning_world import planning_world
from orchestrator.mission.state import WRITTEN_PLAN, PlanStep
from orchestrator.planning import (
    PlanFound,
    check_plan_objects,
    make_plan,
    outcome_event,
    plan_to_bt_xml,
    register_plan_actions,
    register_plan_feasible,
)
from orchestrator.planning.written import check_written_plan
from orchestrator.robot import ActionStatus
from orchestrator.vocabulary import HALTED_BY_MISSION, HUMAN_PLANNER, REBOOT, REPAIR_PLANNER, WORLD_STREAM

NON_CANDIDATE = "NonCandidateForMission"

_GLOBAL_ACTIONS = {
    "LocalizationFailures": "relocalise",
    "CollisionWithMovableObject": "back_up_and_clear",
    "CollisionWithFixedObject": "back_up_and_clear",
    "PathPlanningProblem": "back_up_and_clear",
}


def mission_registry() -> Registry:
    """A BT registry with every node the main tree and the plans use."""
    reg = Registry()
    reg.register_action("WaitForGoal", wait_for_goal, description="RUNNING until the mission has a goal")
    reg.register_condition("PlanValid", plan_valid, description="a feasible plan is dispatched")
    reg.register_action(
        "Planning",
        planning,
        replanning_running,
        description="plan_manager: world -> PDDL -> plan -> BT (a goal's missing component goes to recovery)",
    )
    reg.register(TreeSlot, "ExecutePlan")
    reg.register_condition("PlanMonitor", plan_monitor, description="no new order waits to be planned in")
    reg.register_action(
        "Replanning",
        replanning_start,
        replanning_running,
        replanning_halted,
        description="diagnose, choose a strategy by the ontology's rules, adapt",
    )
    reg.register_condition("RecoverableBySystem", recoverable_by_system, description="a system-level recovery can help")
    reg.register_action(
        "GlobalRecovery",
        global_start,
        global_running,
        global_halted,
        description="system-level recovery (relocalise, back up and clear, restart)",
    )
    reg.register_action("AbortMission", abort_mission, description="CallHelp, NonCandidateForMission, abort")
    reg.register_action("MissionComplete", mission_complete, description="record the mission's success")
    register_plan_actions(reg, action_start, action_running, action_halted)
    register_plan_feasible(reg, plan_feasible)
    return reg


@functools.cache
def shared_mission_registry() -> Registry:
    """One `mission_registry()` for every mission of the process, never registered into after it is built:
    the main tree and the plans' trees, validated once against it, are reused by every load."""
    return mission_registry()


# -- goal and planning ----------------------------------------------------------------


def wait_for_goal(node) -> Status:
    return SUCCESS if node.context.state.orders else RUNNING


def plan_valid(node) -> bool:
    ctx: MissionContext = node.context
    return ctx.state.plan_id is not None and infeasibility(ctx) is None


def planning(node) -> Status:
    """One plan_manager attempt; SUCCESS with the plan's tree dispatched.

    FAILURE without planning when the robot is NonCandidateForMission (the mission aborts
    with that reason). A goal naming a component the log knows is missing is a failure
    handed to recovery (an equivalent task), not to the planner, which would not know it.
    """
    ctx: MissionContext = node.context
    state = ctx.state
    if state.abort_reason is not None:
        return FAILURE
    status = ctx.world.robot_status(state.robot)
    if status == NON_CANDIDATE:
        state.abort_reason = f"robot {state.robot} is {NON_CANDIDATE}: return it to service first"
        return FAILURE
    lost = lost_component(ctx)
    if lost is not None:
        return recover_lost(ctx, lost)
    if state.written_plan is not None:  # a person wrote the first plan
        return SUCCESS if dispatch_written_plan(ctx) else FAILURE
    return SUCCESS if plan_and_dispatch(ctx, old_plan=None, reason="") else FAILURE


@dataclass(frozen=True, slots=True)
class LostComponent:
    """An open order's component that no plan of this mission can load: where it was to be, and why not."""

    order_id: str
    component: str
    where: str
    symptom: str
    detail: str


def lost_component(ctx: MissionContext) -> LostComponent | None:
    """The first open order naming a component out of this mission's reach: missing, nowhere known, on
    another robot, or held by another mission that reserved it first (another worker's mission may plan
    for it at the same instant). None when every named component is within reach."""
    state = ctx.state
    held = ctx.world.reserved_by_others(state.mission_id)
    for order in state.open_orders():
        name = order.component
        if name is None or name in state.carrying:
            continue
        known = ctx.world.component_or_none(name)
        believed = known.believed_location if known is not None else None
        if name in state.missing or known is None or believed is None:
            where = (known.expected_location or known.location or "") if known is not None else ""
            return LostComponent(
                order.order_id,
                name,
                where,
                f"{name} for {order.order_id} is missing (recorded in the log before planning)",
                "the goal names a component the world model places nowhere",
            )
        if believed == state.robot:
            continue
        if adapt.out_of_reach(ctx, believed):
            return LostComponent(
                order.order_id,
                name,
                known.expected_location or "",
                f"{name} for {order.order_id} is on {believed}, out of this robot's reach",
                "the order names a component another robot carries",
            )
        if name in held:
            holder = ctx.world.reservations()[name][0]
            return LostComponent(
                order.order_id,
                name,
                believed,
                f"{name} for {order.order_id} is held by mission {holder}, which reserved it first",
                "the order names a component another mission's plan loads",
            )
    return None


def recover_lost(ctx: MissionContext, lost: LostComponent) -> Status:
    """Hand an order's lost component to recovery (an equivalent task), not to the planner, which would
    not know the world has no such component within reach."""
    failure = ctx.fail(
        "planning",
        ("wait_until_loading", lost.where, lost.component, ctx.state.robot),
        lost.symptom,
        adapt.OBJECT_NOT_FOUND,
        lost.detail,
    )
    return _carry_out(ctx, adapt.decide_recovery(ctx, failure), failure.failure_id)


def plan_and_dispatch(ctx: MissionContext, old_plan: str | None, reason: str, failure_id: str = "") -> bool:
    state = ctx.state
    try:
        world = planning_world(ctx.world, state)
        task, outcome = make_plan(world, ctx.planner, time_limit=ctx.planning_time_limit)
    except PlanningError as exc:
        ctx.emit(PlannerCrashed(state.mission_id, getattr(ctx.planner, "name", "planner"), 0, str(exc), ""))
        state.planning_failed = True
        return False
    if not isinstance(outcome, PlanFound):
        ctx.emit(outcome_event(outcome, state.mission_id, "", task.problem_text))
        state.planning_failed = True
        return False
    plan_id = state.next_plan_id()
    ctx.emit(outcome_event(outcome, state.mission_id, plan_id, task.problem_text))
    state.planning_failed = False
    state.replan_reason = None
    state.component_orders = {d.component: d.order_id for d in task.deliveries}
    _dispatch(ctx, plan_id, outcome.actions, old_plan, reason, failure_id, world)
    return True


def resume_with(
    ctx: MissionContext, actions: tuple[tuple[str, ...], ...], old_plan: str | None, reason: str, failure_id: str
) -> bool:
    """Dispatch a repaired plan (the rest of the old one) without calling the planner; False when the
    world no longer knows what it names (recorded as a planner crash, as a planner's would be)."""
    state = ctx.state
    try:
        world = planning_world(ctx.world, state, loads={a[2]: a[1] for a in actions if a[0] == "wait_until_loading"})
        check_plan_objects(actions, world)
    except PlanningError as exc:
        ctx.emit(PlannerCrashed(state.mission_id, REPAIR_PLANNER, 0, str(exc), ""))
        state.planning_failed = True
        return False
    plan_id = state.next_plan_id()
    ctx.emit(
        PlanProduced(
            state.mission_id, plan_id, actions, float(len(actions)), REPAIR_PLANNER, "1", 0.0, f"repair-of-{old_plan}"
        )
    )
    _dispatch(ctx, plan_id, actions, old_plan, reason, failure_id, world)
    return True


def dispatch_written_plan(ctx: MissionContext) -> bool:
    """Check the plan a person wrote on the world as it is now; dispatch it (planner "human"), or record why
    not (PlanNotFound naming the failing step) and let the planner make the next plan."""
    state = ctx.state
    assert state.written_plan is not None
    actions, author = state.written_plan
    state.written_plan = None
    state.unplanned_orders = [o for o in state.unplanned_orders if o != WRITTEN_PLAN]
    world = planning_world(ctx.world, state)
    text = "\n".join(f"({' '.join(a)})" for a in actions)
    check = check_written_plan(text, world, f"plan by {author}")
    if check.error is not None:  # the world moved on since the API checked it: the planner takes over
        ctx.emit(PlanNotFound(state.mission_id, HUMAN_PLANNER, check.error, ""))
        return plan_and_dispatch(ctx, state.plan_id, f"the plan written by {author} was refused")
    plan_id = state.next_plan_id()
    ctx.emit(PlanProduced(state.mission_id, plan_id, actions, check.cost, HUMAN_PLANNER, "1", 0.0, f"by-{author}"))
    _dispatch(ctx, plan_id, actions, state.plan_id, f"plan written by {author}", "", world)
    return True


def _dispatch(ctx: MissionContext, plan_id: str, actions, old_plan, reason, failure_id, world) -> None:
    state = ctx.state
    xml = plan_to_bt_xml(actions, world) if actions else _empty_plan_xml()
    _, root = load_root(xml, ctx.registry)
    assert ctx.slot is not None, "the main tree has no ExecutePlan slot"
    ctx.slot.install(root)
    state.plan_id = plan_id
    state.steps = [PlanStep(tuple(a)) for a in actions]
    _reserve(ctx, tuple(sorted({a[2] for a in actions if a[0] == "wait_until_loading"})))
    # A written plan still waiting keeps the plan monitor failing, so it replaces this one next.
    state.unplanned_orders = [WRITTEN_PLAN] if state.written_plan is not None else []
    if old_plan is not None:
        ctx.emit(PlanAdapted(state.mission_id, old_plan, plan_id, failure_id, reason))
    ctx.emit(TreeDispatched(state.mission_id, plan_id, xml))


def _reserve(ctx: MissionContext, components: tuple[str, ...]) -> None:
    """Hold the components the plan will load (shared inventory: no other mission plans for them)."""
    state = ctx.state
    if components != state.reserved:
        state.reserved = components
        ctx.emit(ComponentsReserved(state.mission_id, components), WORLD_STREAM)


def release_reservations(ctx: MissionContext) -> None:
    """The mission ends: what it held is free for other missions."""
    _reserve(ctx, ())


def _empty_plan_xml() -> str:
    return (
        '<root BTCPP_format="4"><BehaviorTree ID="PlanManagerTree"><ReactiveSequence>'
        "<PlanFeasible/><AlwaysSuccess/></ReactiveSequence></BehaviorTree></root>"
    )


# -- monitoring and replanning ---------------------------------------------------------


def plan_monitor(node) -> bool:
    """FAILURE (so Replanning runs) when an order arrived that the plan does not serve yet, or
    one it serves was withdrawn."""
    state = node.context.state
    return not state.unplanned_orders and state.replan_reason is None


def replanning_start(node) -> Status:
    ctx: MissionContext = node.context
    state = ctx.state
    state.deferred = None
    failure = state.current_failure
    if failure is None:
        if state.replan_reason is not None and not state.unplanned_orders:
            return _carry_out(ctx, adapt.Adaptation("replan", state.replan_reason), "")
        if not state.unplanned_orders:
            failure = ctx.fail("monitor", (), "the plan failed without a reported cause", None)
        elif state.cancelled is not None:
            return _carry_out(ctx, adapt.Adaptation("replan", f"{state.cancelled}: back to the dock"), "")
        elif state.written_plan is not None:
            return SUCCESS if dispatch_written_plan(ctx) else FAILURE
        else:
            new = ", ".join(state.unplanned_orders)
            return _carry_out(ctx, adapt.Adaptation("replan", f"new order(s) {new}"), "")
    return _carry_out(ctx, adapt.decide_recovery(ctx, failure), failure.failure_id)


def replanning_running(node) -> Status:
    ctx: MissionContext = node.context
    if recharge.docking(ctx):
        return recharge.poll(ctx)
    failure = ctx.state.current_failure
    if failure is not None and ctx.state.replan_reason is not None and ctx.state.serves_only_withdrawn(failure.task):
        # The order the failed task served was withdrawn while its recovery waited: decide again.
        ctx.state.deferred, ctx.state.help = None, None
        return _carry_out(ctx, adapt.decide_recovery(ctx, failure), failure.failure_id)
    waiting = ctx.state.deferred
    if waiting is not None:
        adaptation, failure_id, due = waiting
        if ctx.now() + 1e-9 < due:
            return RUNNING
        ctx.state.deferred = None
        return _carry_out(ctx, adaptation, failure_id, deferred=True)
    help_request = ctx.state.help
    if help_request is None:
        return FAILURE
    answer = ctx.answers.get(help_request.request_id)
    if answer is None:
        waited = ctx.now() - ctx.state.help_since
        if waited + 1e-9 < ctx.policy.help_timeout:
            return RUNNING
        ctx.emit(HelpTimedOut(ctx.state.mission_id, help_request.request_id, round(waited, 6)))
        ctx.state.help = None
        return FAILURE
    failure_id = ctx.state.current_failure.failure_id if ctx.state.current_failure else ""
    return _carry_out(ctx, adapt.apply_answer(ctx, answer), failure_id)


def replanning_halted(node) -> None:
    """A recharge's drive to the dock is halted with the node (the robot stops where it is)."""
    recharge.halt(node.context)


def _carry_out(ctx: MissionContext, adaptation: adapt.Adaptation, failure_id: str, deferred: bool = False) -> Status:
    state = ctx.state
    if adaptation.kind == "wait":
        return RUNNING
    if adaptation.kind == "recharge":
        return recharge.start(ctx, adaptation, failure_id)
    if adaptation.delay > 0 and not deferred:
        state.deferred = (adaptation, failure_id, ctx.now() + adaptation.delay)
        return RUNNING
    if adaptation.kind == "fail":
        return FAILURE
    old = state.plan_id
    if adaptation.kind == "resume":
        ok = resume_with(ctx, adaptation.actions, old, adaptation.reason, failure_id)
    elif (lost := lost_component(ctx)) is not None:
        # Taken since (another robot loaded it, another worker's mission reserved it first): recover again;
        # each pass rules one more component out, so this ends.
        return recover_lost(ctx, lost)
    else:
        ok = plan_and_dispatch(ctx, old, adaptation.reason, failure_id)
    if ok:
        state.current_failure = None
        state.recharge = None
    return SUCCESS if ok else FAILURE


# -- global recovery and the end -------------------------------------------------------


def recoverable_by_system(node) -> bool:
    """System-level recovery cannot help a goal no plan reaches, a mission a human aborted, or a
    battery too low (restarting or backing up charges nothing)."""
    state = node.context.state
    low_battery = state.current_failure is not None and state.current_failure.failure_kind == adapt.LOW_BATTERY
    return not state.planning_failed and state.abort_reason is None and not low_battery


def global_start(node) -> Status:
    ctx: MissionContext = node.context
    state = ctx.state
    kind = state.current_failure.failure_kind if state.current_failure else None
    action = _GLOBAL_ACTIONS.get(kind or "", "restart_software")
    handle = getattr(ctx.adapter, action)(state.robot)
    ctx.handles[node.path] = handle
    ctx.emit(ActionStarted(state.mission_id, state.robot, action, handle.arg_values, ctx.adapter.action_id(handle)))
    state.global_recoveries += 1
    return RUNNING


def global_running(node) -> Status:
    ctx: MissionContext = node.context
    finished = ctx.poll_finished(node.path)
    if finished is None:
        return RUNNING
    handle, result = finished
    state = ctx.state
    ctx.emit(
        GlobalRecoveryPerformed(
            state.mission_id, state.robot, handle.action, state.global_recoveries, result.status.value
        )
    )
    if ctx.slot is not None:
        ctx.slot.clear()
    state.plan_id, state.steps, state.current_failure = None, [], None
    return SUCCESS if result.status is ActionStatus.SUCCESS else FAILURE


def global_halted(node) -> None:
    ctx: MissionContext = node.context
    handle = ctx.handles.pop(node.path, None)
    if handle is not None and ctx.adapter.poll(handle).status is ActionStatus.RUNNING:
        ctx.adapter.halt(handle)
        state = ctx.state
        ctx.emit(
            ActionFinished(
                state.mission_id,
                state.robot,
                handle.action,
                handle.arg_values,
                ActionStatus.HALTED.value,
                None,
                HALTED_BY_MISSION,
                ctx.adapter.action_id(handle),
            )
        )


def abort_mission(node) -> Status:
    """Out of recoveries: ask a human, take the robot out of service, end the mission."""
    ctx: MissionContext = node.context
    state = ctx.state
    reason = state.abort_reason or (
        "no feasible plan" if state.planning_failed else "contextual and global recoveries exhausted"
    )
    ctx.emit(HelpRequested(state.mission_id, state.next_help_id(), f"mission aborted: {reason}", (REBOOT,)))
    if ctx.world.robot_status(state.robot) != NON_CANDIDATE:
        ctx.emit(RobotStatusChanged(state.robot, NON_CANDIDATE, reason), WORLD_STREAM)
    release_reservations(ctx)
    ctx.emit(MissionAborted(state.mission_id, reason))
    state.outcome = "aborted"
    return FAILURE


def mission_complete(node) -> Status:
    ctx: MissionContext = node.context
    release_reservations(ctx)
    if ctx.state.cancelled is not None:  # the way back is done
        ctx.emit(MissionCancelled(ctx.state.mission_id, ctx.state.cancelled, tuple(sorted(ctx.state.delivered))))
        ctx.state.outcome = "cancelled"
        return SUCCESS
    ctx.emit(MissionCompleted(ctx.state.mission_id, tuple(sorted(ctx.state.delivered))))
    ctx.state.outcome = "completed"
    return SUCCESS
