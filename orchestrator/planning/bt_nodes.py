"""Register the plan's action nodes and the PlanFeasible condition in a BT registry.

The node ids and input ports come from `actions.ACTION_PORTS`, so a tree written by
`bt_export` always validates against the registry. The callables (what an action
does on the robot, when a plan is feasible) belong to the caller; none are given here.
"""

from __future__ import annotations

from collections.abc import Callable

from orchestrator.bt import InputPort, Registry
from orchestrator.planning.actions import ACTION_PORTS, PLAN_FEASIBLE


def register_plan_actions(
    registry: Registry,
    on_start: Callable,
    on_running: Callable | None = None,
    on_halted: Callable | None = None,
) -> None:
    """One StatefulAction per plan action, all sharing the given callables (each gets the node;
    `node.id` tells which action it is, `node.get_input(port)` its arguments)."""
    for name, table in ACTION_PORTS.items():
        registry.register_action(
            name,
            on_start,
            on_running,
            on_halted,
            ports=[InputPort(port) for _, port in table],
            description=f"plan action {name} ({' '.join(port for _, port in table)})",
        )


def register_plan_feasible(registry: Registry, check: Callable) -> None:
    """The condition of Fig. 6 that the plan stays feasible; `check(node)` returns a bool."""
    registry.register_condition(PLAN_FEASIBLE, check, description="the plan is still feasible")
