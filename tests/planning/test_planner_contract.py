"""The contract every planner behind the plan_manager keeps, written once."""

import pytest

from orchestrator.events import PlanProduced
from orchestrator.planning.fast_downward import LAMA_FIRST, LAZY_GREEDY_FF
from orchestrator.planning.manager import build_problem, solve
from orchestrator.planning.outcomes import NoPlanFound, PlanFound, outcome_event
from orchestrator.planning.per_robot import PerRobot
from orchestrator.planning.pyperplan_planner import Pyperplan
from orchestrator.planning.resident import ResidentFastDownward
from tests.paper_plans import FIG_6
from tests.planning.planning_lab import case_4_1, closed_warehouse_1


@pytest.fixture(
    params=[
        LAMA_FIRST,
        LAZY_GREEDY_FF,
        Pyperplan(),
        PerRobot(LAMA_FIRST),
        ResidentFastDownward(LAMA_FIRST),
        PerRobot(ResidentFastDownward(LAMA_FIRST)),
    ],
    ids=lambda p: f"{type(p).__name__}:{p.name}",
)
def planner(request):
    return request.param


def test_planner_solves_case_4_1_with_the_fig_6_plan(planner):
    task = build_problem(case_4_1())
    outcome = solve(task, planner)
    assert isinstance(outcome, PlanFound)
    assert outcome.actions == FIG_6
    assert outcome.cost == 167.0
    assert outcome.planner == planner.name
    assert outcome.input_hash == task.input_hash
    assert outcome.planner_version and outcome.wall_time > 0


def test_planner_result_fits_a_plan_produced_event(planner):
    task = build_problem(case_4_1())
    event = outcome_event(solve(task, planner), "mission-1", "plan-1", problem=task.problem_text)
    assert isinstance(event, PlanProduced)
    assert event.actions == FIG_6 and event.problem == task.problem_text


def test_planner_reports_no_plan_for_an_unreachable_box(planner):
    task = build_problem(closed_warehouse_1(case_4_1()))
    outcome = solve(task, planner)
    assert isinstance(outcome, NoPlanFound)
    assert outcome.reason and outcome.input_hash == task.input_hash


def test_planner_is_deterministic(planner):
    task = build_problem(case_4_1().with_component_at("box_1", "workstation_3"))
    first, second = solve(task, planner), solve(task, planner)
    assert first.actions == second.actions and first.cost == second.cost
