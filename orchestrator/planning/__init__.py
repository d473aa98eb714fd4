"""The plan_manager (paper Figs. 4-6): world state -> PDDL -> planner -> checked plan -> BT XML.

Public API: build a `WorldState`, `make_plan(world)` (or `build_problem` + `solve`)
-> a `PlanOutcome`, `outcome_event(outcome, mission_id, plan_id)` -> the event to
append, `plan_to_bt_xml(actions, world)` -> the tree of Fig. 6 (per-robot branches that
keep the plan's cross-robot orderings).
"""

from orchestrator.planning.bt_export import TREE_ID, check_plan_objects, plan_to_bt_xml
from orchestrator.planning.bt_nodes import register_plan_actions, register_plan_feasible
from orchestrator.planning.fast_downward import LAMA_FIRST, LAZY_GREEDY_FF, FastDownward
from orchestrator.planning.manager import (
    DEFAULT_MOVES,
    DEFAULT_PLANNER,
    build_problem,
    check_task,
    make_plan,
    solve,
)
from orchestrator.planning.outcomes import (
    NoPlanFound,
    PlanFound,
    Planner,
    PlannerFailure,
    PlanningTimeout,
    PlanOutcome,
    outcome_event,
)
from orchestrator.planning.per_robot import PerRobot
from orchestrator.planning.problem import ROADS, SHORTEST_PATHS, Delivery, PlanningTask
from orchestrator.planning.pyperplan_planner import Pyperplan
from orchestrator.planning.resident import ResidentFastDownward
from orchestrator.planning.validate import PlanCheck, check_plan
from orchestrator.planning.world import (
    HIGH_PRIORITY,
    LOW_PRIORITY,
    Component,
    Location,
    Order,
    Road,
    Robot,
    WorldState,
    complete_roads,
)

__all__ = [
    "DEFAULT_MOVES",
    "DEFAULT_PLANNER",
    "HIGH_PRIORITY",
    "LAMA_FIRST",
    "LAZY_GREEDY_FF",
    "LOW_PRIORITY",
    "ROADS",
    "SHORTEST_PATHS",
    "TREE_ID",
    "Component",
    "Delivery",
    "FastDownward",
    "Location",
    "NoPlanFound",
    "Order",
    "PerRobot",
    "PlanCheck",
    "PlanFound",
    "PlanOutcome",
    "Planner",
    "PlannerFailure",
    "PlanningTask",
    "PlanningTimeout",
    "Pyperplan",
    "ResidentFastDownward",
    "Road",
    "Robot",
    "WorldState",
    "build_problem",
    "check_plan",
    "check_plan_objects",
    "check_task",
    "complete_roads",
    "make_plan",
    "outcome_event",
    "plan_to_bt_xml",
    "register_plan_actions",
    "register_plan_feasible",
    "solve",
]  # fmt: skip
