"""RechargeAtDock carried out: dock (the robot drives back to its station first), charge, plan anew.

Replanning starts it with the adaptation `adaptation.recharge_plan` decided, polls the dock
action it commands (recorded as ActionStarted / ActionFinished like a plan node's), then
waits docked for as long as the energy model says charging to the target takes and hands
Replanning a `replan` adaptation, deferred to that sim time. It decides no strategy.
"""

from __future__ import annotations

from orchestrator.bt import FAILURE, RUNNING, Status
from orchestrator.events import ActionFinished, ActionStarted
from orchestrator.mission.adaptation import Adaptation
from orchestrator.mission.context import MissionContext
from orchestrator.mission.energy import charging_time
from orchestrator.robot import ActionStatus
from orchestrator.vocabulary import HALTED_BY_MISSION

#: The handle key of a recharge's dock action (started by Replanning, not by a plan node).
RECHARGE_DOCK = "recharge:dock"


def start(ctx: MissionContext, adaptation: Adaptation, failure_id: str) -> Status:
    """Begin a recharge to `adaptation.details["target"]`: RUNNING (docking or charging)."""
    state = ctx.state
    state.recharge = (float(adaptation.details["target"]), failure_id)
    if state.docked:
        return _charge_then_replan(ctx)
    handle = ctx.adapter.start("dock", {"r": state.robot})
    ctx.handles[RECHARGE_DOCK] = handle
    ctx.emit(ActionStarted(state.mission_id, state.robot, "dock", handle.arg_values, ctx.adapter.action_id(handle)))
    return RUNNING


def docking(ctx: MissionContext) -> bool:
    """Whether a recharge's dock action is under way."""
    return RECHARGE_DOCK in ctx.handles


def poll(ctx: MissionContext) -> Status:
    """RUNNING while docking, then while charging; FAILURE when the robot could not dock."""
    finished = ctx.poll_finished(RECHARGE_DOCK)
    if finished is None:
        return RUNNING
    handle, result = finished
    _record_finished(ctx, handle, result.status, result.failure_kind, result.detail)
    if result.status is not ActionStatus.SUCCESS:
        return FAILURE
    ctx.state.docked = True
    return _charge_then_replan(ctx)


def halt(ctx: MissionContext) -> None:
    """Stop a recharge's dock action (the node holding it was halted)."""
    handle = ctx.handles.pop(RECHARGE_DOCK, None)
    if handle is not None and ctx.adapter.poll(handle).status is ActionStatus.RUNNING:
        ctx.adapter.halt(handle)
        _record_finished(ctx, handle, ActionStatus.HALTED, None, HALTED_BY_MISSION)


def _record_finished(ctx: MissionContext, handle, status: ActionStatus, kind: str | None, detail: str) -> None:
    state = ctx.state
    ctx.emit(
        ActionFinished(
            state.mission_id,
            state.robot,
            handle.action,
            handle.arg_values,
            status.value,
            kind,
            detail,
            ctx.adapter.action_id(handle),
        )
    )


def _charge_then_replan(ctx: MissionContext) -> Status:
    """Wait docked for as long as the energy model says charging to the target takes, then replan."""
    state = ctx.state
    assert state.recharge is not None
    target, failure_id = state.recharge
    level = ctx.world.battery(state.robot)
    seconds = charging_time(level if level is not None else 0.0, target, ctx.energy)
    replan = Adaptation("replan", f"recharged at the dock to {target:.3f} in {seconds:.0f} s")
    state.deferred = (replan, failure_id, ctx.now() + seconds)
    return RUNNING
