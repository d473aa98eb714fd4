"""The plan_manager (paper Figs. 4-6): world state -> PDDL -> planner -> checked plan -> BT XML.

The functions the mission engine calls. A plan is accepted only after it has been
simulated on the parsed problem (`validate.py`); a planner that returns an invalid
plan is recorded as PlannerCrashed. No event store access here: callers append
the event `outcome_event` gives them.
"""

from __future__ import annotations

from orchestrator.errors import PlanningError
from orchestrator.planning.actions import check_domain_parameters
from orchestrator.planning.bt_export import check_plan_objects, plan_to_bt_xml
from orchestrator.planning.fast_downward import LAMA_FIRST
from orchestrator.planning.outcomes import PlanFound, Planner, PlannerFailure, PlanOutcome
from orchestrator.planning.pddl_check import ParsedTask, parse_task
from orchestrator.planning.per_robot import PerRobot
from orchestrator.planning.problem import SHORTEST_PATHS, PlanningTask, build_task
from orchestrator.planning.resident import ResidentFastDownward
from orchestrator.planning.validate import check_plan
from orchestrator.planning.world import WorldState

#: The planner the plan_manager uses unless told otherwise: Fast Downward lama-first on
#: each robot's share (ops/bench/planning.py measured it against whole-task planners),
#: run by the resident Fast Downward (the driver's plans, without its interpreter starts).
DEFAULT_PLANNER: Planner = PerRobot(ResidentFastDownward(LAMA_FIRST))
#: Moves between any two connected locations, costed by the shortest way by road.
DEFAULT_MOVES = SHORTEST_PATHS
DEFAULT_TIME_LIMIT = 60.0
DEFAULT_MEMORY_LIMIT_MB = 2048


def build_problem(world: WorldState, domain_path: str | None = None, *, moves: str = DEFAULT_MOVES) -> PlanningTask:
    """The PDDL task for `world`, parsed and checked; PlanningError names file and line."""
    task = build_task(world, domain_path, moves=moves)
    check_task(task)
    return task


def check_task(task: PlanningTask) -> ParsedTask:
    """Parse domain and problem with the `pddl` library and check the action port table."""
    parsed = parse_task(task.domain_text, task.domain_file, task.problem_text, task.problem_file)
    check_domain_parameters({a.name: tuple(f"?{p.name}" for p in a.parameters) for a in parsed.domain.actions})
    return parsed


def make_plan(
    world: WorldState,
    planner: Planner | None = None,
    *,
    time_limit: float = DEFAULT_TIME_LIMIT,
    memory_limit_mb: int = DEFAULT_MEMORY_LIMIT_MB,
    domain_path: str | None = None,
    moves: str = DEFAULT_MOVES,
) -> tuple[PlanningTask, PlanOutcome]:
    """Build the task for `world`, run `planner` (default: DEFAULT_PLANNER) and check its plan."""
    task = build_problem(world, domain_path, moves=moves)
    return task, solve(task, planner, time_limit=time_limit, memory_limit_mb=memory_limit_mb)


def solve(
    task: PlanningTask,
    planner: Planner | None = None,
    *,
    time_limit: float = DEFAULT_TIME_LIMIT,
    memory_limit_mb: int = DEFAULT_MEMORY_LIMIT_MB,
) -> PlanOutcome:
    """Run a planner on a built task; a plan that does not simulate becomes PlannerFailure."""
    planner = planner or DEFAULT_PLANNER
    outcome = planner.plan(task, time_limit=time_limit, memory_limit_mb=memory_limit_mb)
    if not isinstance(outcome, PlanFound):
        return outcome
    parsed = check_task(task)
    check = check_plan(parsed.domain, parsed.problem, outcome.actions)
    if not check.valid:
        return PlannerFailure(outcome.planner, 0, f"invalid plan: {check.error}", outcome.input_hash)
    try:
        check_plan_objects(outcome.actions, task.world)
    except PlanningError as exc:
        return PlannerFailure(outcome.planner, 0, str(exc), outcome.input_hash)
    return outcome


__all__ = [
    "DEFAULT_PLANNER",
    "build_problem",
    "check_task",
    "make_plan",
    "plan_to_bt_xml",
    "solve",
]
