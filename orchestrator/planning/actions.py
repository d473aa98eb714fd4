"""The plan actions of the amr_logistics domain and the BT ports each parameter fills.

One explicit table: PDDL action name -> (PDDL parameter, BT port) pairs in PDDL
parameter order, the port names those of Fig. 6. The BT side registers action
nodes under these names with these input ports; nothing here executes an action.
"""

from __future__ import annotations

from orchestrator.errors import PlanningError

ACTION_PORTS: dict[str, tuple[tuple[str, str], ...]] = {
    "undock": (("?r", "r"),),
    "move_base": (("?source", "source"), ("?destination", "destination"), ("?r", "r")),
    "wait_until_loading": (("?l", "l"), ("?o", "o"), ("?r", "r")),
    "wait_until_unload": (("?l", "l"), ("?o", "o"), ("?r", "r")),
    "dock": (("?r", "r"),),
}

#: The port of every action that names the robot doing it (splits plans per robot).
ROBOT_PORT = "r"

#: The condition node of Fig. 6 that keeps checking the plan is still feasible.
PLAN_FEASIBLE = "PlanFeasible"

#: The nodes that keep a step of one robot after a step of another in a split plan
#: (bt_nodes.py): all three name the step's blackboard entry on the same port.
SET_STEP_PENDING = "SetStepPending"
SET_STEP_DONE = "SetStepDone"
WAIT_FOR_STEP = "WaitForStep"
STEP_DONE_PORT = "done"


def action_ports(action: tuple[str, ...]) -> dict[str, str]:
    """The BT port values of one plan step `(name, arg, ...)`, in the table's order."""
    name, *args = action
    table = ACTION_PORTS.get(name)
    if table is None:
        raise PlanningError(f"plan step {' '.join(action)}: no BT action node for {name!r}")
    if len(args) != len(table):
        raise PlanningError(
            f"plan step {' '.join(action)}: {name} takes {len(table)} arguments "
            f"({' '.join(p for p, _ in table)}), got {len(args)}"
        )
    return {port: arg for (_, port), arg in zip(table, args, strict=True)}


def check_domain_parameters(domain_actions: dict[str, tuple[str, ...]]) -> None:
    """The domain's actions and parameter names are exactly those of the table."""
    for name, table in ACTION_PORTS.items():
        params = domain_actions.get(name)
        if params is None:
            raise PlanningError(f"the PDDL domain has no action {name!r}, which the BT needs")
        if tuple(params) != tuple(p for p, _ in table):
            raise PlanningError(
                f"PDDL action {name!r} has parameters {' '.join(params)}, "
                f"the port table expects {' '.join(p for p, _ in table)}"
            )
