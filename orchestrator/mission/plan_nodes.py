"""The plan's action nodes (Fig. 6) and its PlanFeasible condition, bound to the robot adapter.

Each action node starts its action on the robot, polls it every tick and records
ActionStarted / ActionFinished; a failed action becomes a FailureDetected that the
next Replanning handles. Halting a running action asks the robot one last time,
so a failure that happened during the last simulation step is not lost, then halts
it. PlanFeasible checks, every tick, that what the rest of the plan needs is still
where the world model believes it, and that the battery carries the rest of the plan.
"""

from __future__ import annotations

from orchestrator.bt import FAILURE, RUNNING, SUCCESS, Status
from orchestrator.events import ActionFinished, ActionStarted
from orchestrator.mission.context import MissionContext
from orchestrator.mission.energy import plan_demand
from orchestrator.mission.planning_world import robot_location
from orchestrator.mission.state import DONE, FAILED, PENDING, PlanStep
from orchestrator.mission.state import RUNNING as STEP_RUNNING
from orchestrator.planning.actions import ACTION_PORTS
from orchestrator.robot import LOW_BATTERY, ActionRejected, ActionResult, ActionStatus
from orchestrator.vocabulary import HALTED_BY_MISSION

OBJECT_NOT_FOUND = "ObjectNotFound"


def _action_of(node) -> tuple[str, ...]:
    return (node.id, *(node.get_input(port) for _, port in ACTION_PORTS[node.id]))


def _step_for(ctx: MissionContext, action: tuple[str, ...]) -> PlanStep | None:
    for step in ctx.state.steps:
        if step.action == action and step.status in (PENDING, STEP_RUNNING):
            return step
    return None


def action_start(node) -> Status:
    ctx: MissionContext = node.context
    action = _action_of(node)
    step = _step_for(ctx, action)
    args = {port: node.get_input(port) for _, port in ACTION_PORTS[node.id]}
    try:
        handle = ctx.adapter.start(action[0], args)
    except ActionRejected as exc:
        # Recorded as started and failed at once; with no action id it is no command for the robot.
        ctx.emit(ActionStarted(ctx.state.mission_id, ctx.state.robot, action[0], action[1:]))
        return _finish(ctx, action, step, ActionResult(ActionStatus.FAILURE, "SoftwareError", str(exc)))
    ctx.emit(ActionStarted(ctx.state.mission_id, ctx.state.robot, action[0], action[1:], ctx.adapter.action_id(handle)))
    ctx.handles[node.path] = handle
    if step is not None:
        step.status = STEP_RUNNING
    return RUNNING


def action_running(node) -> Status:
    ctx: MissionContext = node.context
    finished = ctx.poll_finished(node.path)
    if finished is None:
        return RUNNING
    action = _action_of(node)
    return _finish(ctx, action, _step_for(ctx, action), finished[1], ctx.adapter.action_id(finished[0]))


def action_halted(node) -> None:
    ctx: MissionContext = node.context
    handle = ctx.handles.pop(node.path, None)
    if handle is None:
        return
    action = _action_of(node)
    step = _step_for(ctx, action)
    result = ctx.adapter.poll(handle)
    if result.status is ActionStatus.RUNNING:
        ctx.adapter.halt(handle)
        result = ActionResult(ActionStatus.HALTED, None, HALTED_BY_MISSION)
        if step is not None:
            step.status = PENDING
    _finish(ctx, action, step, result, ctx.adapter.action_id(handle))


def _finish(
    ctx: MissionContext, action: tuple[str, ...], step: PlanStep | None, result: ActionResult, action_id: str = ""
) -> Status:
    state = ctx.state
    ctx.emit(
        ActionFinished(
            state.mission_id,
            state.robot,
            action[0],
            action[1:],
            result.status.value,
            result.failure_kind,
            result.detail,
            action_id,
        )
    )
    if result.status is ActionStatus.SUCCESS:
        if step is not None:
            step.status = DONE
        apply_success(ctx, action)
        return SUCCESS
    if result.status is ActionStatus.HALTED:
        return FAILURE
    if step is not None:
        step.status = FAILED
    if state.current_failure is None:
        ctx.fail(
            "action",
            action,
            f"{action[0]} failed: {result.detail or result.failure_kind}",
            result.failure_kind,
            result.detail,
        )
    return FAILURE


def apply_success(ctx: MissionContext, action: tuple[str, ...]) -> None:
    """What a finished action changes in the mission: docked, carried, delivered."""
    state = ctx.state
    name = action[0]
    if name == "undock":
        state.docked = False
    elif name == "dock":
        state.docked = True
    elif name == "wait_until_loading":
        state.carrying.append(action[2])
    elif name == "wait_until_unload":
        location, component = action[1], action[2]
        if component in state.carrying:
            state.carrying.remove(component)
        order = state.order_of(action)
        if order is not None and order.destination == location:
            state.delivered.append(order.order_id)


_DETAILS = {
    OBJECT_NOT_FOUND: "the world model no longer places the component where the plan loads it",
    LOW_BATTERY: "the battery left does not carry the rest of the plan and the policy's reserve",
}


def plan_feasible(node) -> bool:
    """Fig. 6's PlanFeasible: every component the rest of the plan loads is where it is believed,
    and the battery carries the rest of the plan."""
    ctx: MissionContext = node.context
    problem = infeasibility(ctx)
    if problem is None:
        return True
    step, symptom, kind = problem
    if ctx.state.current_failure is None:
        ctx.fail("monitor", step.action, symptom, kind, _DETAILS[kind])
    return False


def infeasibility(ctx: MissionContext) -> tuple[PlanStep, str, str] | None:
    """Why the rest of the plan cannot be carried out, with the step it fails at and the failure kind:
    the first pending load whose component the world model does not place at its location
    (ObjectNotFound), else a battery short of what the unfinished steps need (LowBattery)."""
    believed = ctx.world.believed_locations()
    lost = ctx.world.reserved_first_by_others(ctx.state.mission_id) if ctx.state.reserved else {}
    for step in ctx.state.steps:
        if step.status != PENDING or step.name != "wait_until_loading":
            continue
        location, component = step.action[1], step.action[2]
        if component in ctx.state.missing or believed.get(component) != location:
            return step, f"{component} is not at {location} (world model: {believed.get(component)})", OBJECT_NOT_FOUND
        if component in lost:
            # Another worker's mission planned for it at the same instant, and its reservation came first.
            return step, f"{component} is held by mission {lost[component]}, which reserved it first", OBJECT_NOT_FOUND
    return battery_shortfall(ctx)


def battery_shortfall(ctx: MissionContext) -> tuple[PlanStep, str, str] | None:
    """The first unfinished step, when the battery is below what the unfinished steps need plus
    the policy's reserve (the simulator's energy model); None while it suffices or is unknown."""
    level = ctx.world.battery(ctx.state.robot)
    unfinished = [s for s in ctx.state.steps if s.status in (PENDING, STEP_RUNNING)]
    if level is None or not unfinished:
        return None
    xy = ctx.world.robot_xy(ctx.state.robot) or robot_location(ctx.world, ctx.state)[1]
    # Asked every tick, and the answer changes only with a new pose or plan step: the last one is kept.
    key = (xy, tuple(s.action for s in unfinished), ctx.energy)
    locations, memo = ctx.world.locations_answer(), ctx.demand_memo
    if memo is not None and memo[1] is locations and memo[0] == key:
        demand = memo[2]
    else:
        demand = plan_demand((s.action for s in unfinished), ctx.world, xy, ctx.energy)
        ctx.demand_memo = (key, locations, demand)
    needed = demand.energy + ctx.policy.battery_reserve
    if level + 1e-9 >= needed:
        return None
    return (
        unfinished[0],
        f"battery {level:.3f} < {needed:.3f} (the rest of the plan: {demand.energy:.3f} for "
        f"{demand.distance:.0f} m in {demand.seconds:.0f} s, reserve {ctx.policy.battery_reserve:g})",
        LOW_BATTERY,
    )
