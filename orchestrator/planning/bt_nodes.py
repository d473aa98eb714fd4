"""Register the plan's action nodes, the PlanFeasible condition and the step-ordering nodes in a BT registry.

The node ids and input ports come from `actions.ACTION_PORTS`, so a tree written by
`bt_export` always validates against the registry. The callables (what an action
does on the robot, when a plan is feasible) belong to the caller; none are given here.
The ordering nodes (`SetStepPending`, `SetStepDone`, `WaitForStep`) need none: they
only write and read one boolean blackboard entry each.
"""

from __future__ import annotations

from collections.abc import Callable

from orchestrator.bt import RUNNING, SUCCESS, InputPort, Port, Registry, StatefulAction, Status
from orchestrator.bt.ports import OUTPUT
from orchestrator.planning.actions import (
    ACTION_PORTS,
    PLAN_FEASIBLE,
    SET_STEP_DONE,
    SET_STEP_PENDING,
    STEP_DONE_PORT,
    WAIT_FOR_STEP,
)


class SetStepDone(StatefulAction):
    """SUCCESS at once, having set its `done` entry to true: the plan step before it has finished.

    Never RUNNING or FAILURE; halt does nothing (BTCPP's SetBlackboard with a fixed value).
    """

    __slots__ = ()
    ports = (Port(STEP_DONE_PORT, OUTPUT, bool, description="the step's blackboard entry, e.g. {step_4_done}"),)

    def on_start(self) -> Status:
        self.set_output(STEP_DONE_PORT, True)
        return SUCCESS


class SetStepPending(StatefulAction):
    """SUCCESS at once, having set its `done` entry to false (the plan's run starts afresh).

    Never RUNNING or FAILURE; halt does nothing.
    """

    __slots__ = ()
    ports = (Port(STEP_DONE_PORT, OUTPUT, bool, description="the step's blackboard entry, e.g. {step_4_done}"),)

    def on_start(self) -> Status:
        self.set_output(STEP_DONE_PORT, False)
        return SUCCESS


class WaitForStep(StatefulAction):
    """RUNNING while its `done` entry is false or unset; SUCCESS once it is true.

    Never FAILURE; halt does nothing (nothing was started). Put before a step that must
    come after another robot's step, whose SetStepDone sets the same entry.
    """

    __slots__ = ()
    ports = (InputPort(STEP_DONE_PORT, bool, default=False, description="the awaited step's entry"),)

    def on_start(self) -> Status:
        return self.on_running()

    def on_running(self) -> Status:
        return SUCCESS if self.get_input(STEP_DONE_PORT) else RUNNING


def register_plan_actions(
    registry: Registry,
    on_start: Callable,
    on_running: Callable | None = None,
    on_halted: Callable | None = None,
) -> None:
    """One StatefulAction per plan action, all sharing the given callables (each gets the node;
    `node.id` tells which action it is, `node.get_input(port)` its arguments), and the
    step-ordering nodes a plan of several robots uses."""
    for name, table in ACTION_PORTS.items():
        registry.register_action(
            name,
            on_start,
            on_running,
            on_halted,
            ports=[InputPort(port) for _, port in table],
            description=f"plan action {name} ({' '.join(port for _, port in table)})",
        )
    registry.register(SetStepPending, SET_STEP_PENDING)
    registry.register(SetStepDone, SET_STEP_DONE)
    registry.register(WaitForStep, WAIT_FOR_STEP)


def register_plan_feasible(registry: Registry, check: Callable) -> None:
    """The condition of Fig. 6 that the plan stays feasible; `check(node)` returns a bool."""
    registry.register_condition(PLAN_FEASIBLE, check, description="the plan is still feasible")
