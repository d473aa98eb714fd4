import importlib.metadata

from pddl.formatter import domain_to_string, problem_to_string

from orchestrator.planning.manager import build_problem, check_task, solve
from orchestrator.planning.outcomes import NoPlanFound, PlanFound, PlanningTimeout
from orchestrator.planning.pyperplan_planner import Pyperplan, strips_domain, strips_problem
from orchestrator.planning.synthetic import synthetic_world


def test_strips_projection_drops_costs_and_quantifiers(world_4_1):
    parsed = check_task(build_problem(world_4_1))
    domain = domain_to_string(strips_domain(parsed.domain))
    problem = problem_to_string(strips_problem(parsed.problem))
    assert "forall" not in domain and "total-cost" not in domain and ":action-costs" not in domain
    assert "road-length" not in problem and ":metric" not in problem and ":requirements" not in problem
    assert "(:action wait_until_unload" in domain


def test_pyperplan_declines_a_priority_mix_saying_why(world_4_2):
    outcome = solve(build_problem(world_4_2), Pyperplan())
    assert isinstance(outcome, NoPlanFound)
    assert "priority" in outcome.reason and "Fast Downward" in outcome.reason


def test_pyperplan_solves_the_replanned_case(world_4_1_replanned):
    outcome = solve(build_problem(world_4_1_replanned), Pyperplan())
    assert isinstance(outcome, PlanFound)
    assert outcome.actions[1] == ("move_base", "dock", "workstation_2", "idmind")
    assert outcome.planner_version == importlib.metadata.version("pyperplan")


def test_pyperplan_solves_several_robots_without_priorities():
    outcome = solve(build_problem(synthetic_world(2, 3, 6)), Pyperplan())
    assert isinstance(outcome, PlanFound)
    assert {a[-1] for a in outcome.actions} <= {"robot_0", "robot_1"}


def test_other_search_and_heuristic_are_named(world_4_1):
    planner = Pyperplan(search="astar", heuristic="lmcut")
    outcome = solve(build_problem(world_4_1), planner)
    assert outcome.planner == "pyperplan:astar-lmcut" and isinstance(outcome, PlanFound)


def test_pyperplan_times_out_on_a_big_task():
    task = build_problem(synthetic_world(3, 20, 30))
    outcome = Pyperplan().plan(task, time_limit=1.0)
    assert outcome == PlanningTimeout("pyperplan:gbf-hff", 1.0, task.input_hash)


def test_pyperplan_runs_under_the_memory_limit(world_4_1):
    outcome = Pyperplan().plan(build_problem(world_4_1), memory_limit_mb=10)
    assert isinstance(outcome, NoPlanFound)
    assert outcome.reason == "pyperplan ran out of memory (limit 10 MB)"


def test_pyperplan_gives_the_same_plan_every_run():
    # pyperplan iterates sets of strings: without a fixed hash seed this world got 4 plans in 4 runs
    task = build_problem(synthetic_world(2, 6, 10, seed=4))
    plans = {Pyperplan().plan(task).actions for _ in range(4)}
    assert len(plans) == 1
