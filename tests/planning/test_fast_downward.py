import re
from dataclasses import replace
from pathlib import Path

import pytest

from orchestrator.errors import PlanningError
from orchestrator.planning import fast_downward as fd
from orchestrator.planning.fast_downward import LAMA_FIRST, FastDownward, fast_downward_version
from orchestrator.planning.manager import build_problem, solve
from orchestrator.planning.outcomes import NoPlanFound, PlanFound, PlannerFailure, PlanningTimeout
from orchestrator.planning.problem import ROADS
from orchestrator.planning.synthetic import synthetic_world


def test_driver_is_found_inside_the_wheel():
    folder = fd.downward_dir()
    assert (folder / "fast-downward.py").is_file()
    assert folder.parent.name == "up_fast_downward"


def test_version_comes_from_the_driver():
    assert re.match(r"\d+\.\d+ \(git revision", fast_downward_version())


def test_command_sets_time_and_memory_limits():
    cmd = LAMA_FIRST.command(Path("d.pddl"), Path("p.pddl"), 7.5, 512)
    assert cmd[cmd.index("--overall-time-limit") + 1] == "8s"
    assert cmd[cmd.index("--overall-memory-limit") + 1] == "512M"
    assert cmd[cmd.index("--alias") + 1] == "lama-first"


def test_a_configuration_needs_exactly_one_of_alias_and_search():
    with pytest.raises(PlanningError, match="exactly one of alias and search"):
        FastDownward(alias="lama-first", search="astar(blind())")


def test_search_string_configuration_solves(world_4_1_replanned):
    planner = FastDownward(alias=None, search="astar(blind())", label="astar-blind")
    outcome = solve(build_problem(world_4_1_replanned), planner)
    assert outcome.planner == "fast-downward:astar-blind"
    assert [a[0] for a in outcome.actions] == [
        "undock",
        "move_base",
        "wait_until_loading",
        "move_base",
        "wait_until_unload",
        "dock",
    ]
    assert outcome.actions[1] == ("move_base", "dock", "workstation_2", "idmind")


def test_optimal_search_finds_the_cheapest_route():
    # astar(blind()) is cost-optimal: the plan's cost is the best there is
    world = synthetic_world(1, 2, 6, seed=3)
    optimal = solve(build_problem(world), FastDownward(alias=None, search="astar(blind())", label="opt"))
    greedy = solve(build_problem(world), LAMA_FIRST)
    assert isinstance(optimal, PlanFound) and optimal.cost <= greedy.cost


def test_fast_downward_input_error_is_a_crash_with_its_exit_code(world_4_1):
    task = build_problem(world_4_1)
    # Fast Downward refuses numeric fluents; the domain still parses for the pddl library
    bad = replace(task, domain_text=task.domain_text.replace(":action-costs", ":action-costs :numeric-fluents"))
    outcome = LAMA_FIRST.plan(bad)
    assert isinstance(outcome, PlannerFailure)
    assert outcome.exit_code == fd.TRANSLATE_INPUT_ERROR
    assert outcome.input_hash == bad.input_hash and outcome.detail


def test_unknown_search_option_is_a_crash(world_4_1):
    outcome = FastDownward(alias=None, search="no_such_search()", label="bad").plan(build_problem(world_4_1))
    assert isinstance(outcome, PlannerFailure)
    assert outcome.exit_code == fd.SEARCH_INPUT_ERROR


def test_out_of_memory_is_no_plan_with_the_reason():
    task = build_problem(synthetic_world(3, 20, 30))
    outcome = LAMA_FIRST.plan(task, memory_limit_mb=30)
    assert isinstance(outcome, NoPlanFound)
    assert "out of memory" in outcome.reason


@pytest.mark.slow
def test_hard_task_times_out_at_the_limit():
    task = build_problem(synthetic_world(5, 50, 50), moves=ROADS)
    outcome = LAMA_FIRST.plan(task, time_limit=2)
    assert outcome == PlanningTimeout("fast-downward:lama-first", 2.0, task.input_hash)


@pytest.mark.parametrize(
    ("code", "kind"),
    [
        (fd.TRANSLATE_UNSOLVABLE, NoPlanFound),
        (fd.SEARCH_UNSOLVABLE, NoPlanFound),
        (fd.SEARCH_UNSOLVED_INCOMPLETE, NoPlanFound),
        (fd.SEARCH_UNSOLVABLE_WITHIN_BOUND, NoPlanFound),
        (fd.TRANSLATE_OUT_OF_MEMORY, NoPlanFound),
        (fd.SEARCH_OUT_OF_MEMORY, NoPlanFound),
        (fd.TRANSLATE_OUT_OF_TIME, PlanningTimeout),
        (fd.SEARCH_OUT_OF_TIME, PlanningTimeout),
        (fd.SEARCH_OUT_OF_MEMORY_AND_TIME, PlanningTimeout),
        (232, PlanningTimeout),
        (fd.TRANSLATE_CRITICAL_ERROR, PlannerFailure),
        (fd.SEARCH_CRITICAL_ERROR, PlannerFailure),
        (fd.SEARCH_UNSUPPORTED, PlannerFailure),
        (fd.DRIVER_CRITICAL_ERROR, PlannerFailure),
        (fd.DRIVER_INPUT_ERROR, PlannerFailure),
        (fd.DRIVER_UNSUPPORTED, PlannerFailure),
        (-9, PlannerFailure),
        (99, PlannerFailure),
    ],
)
def test_every_exit_code_maps_to_one_outcome(code, kind, tmp_path):
    outcome = LAMA_FIRST._outcome(code, tmp_path, "", "driver said no", "h", 0.5, 60.0)
    assert type(outcome) is kind
    if kind is PlannerFailure:
        assert outcome.exit_code == code and outcome.detail == "driver said no"


@pytest.mark.parametrize("code", fd.PLAN_FOUND)
def test_plan_found_codes_read_the_best_plan_file(code, tmp_path):
    (tmp_path / "plan.1").write_text("(undock r)\n(dock r)\n; cost = 9 (general cost)\n")
    (tmp_path / "plan.2").write_text("(dock r)\n; cost = 4 (general cost)\n")
    outcome = LAMA_FIRST._outcome(code, tmp_path, "", "", "h", 0.5, 60.0)
    assert isinstance(outcome, PlanFound)
    assert outcome.actions == (("dock", "r"),) and outcome.cost == 4.0


def test_success_without_a_plan_file_is_a_crash(tmp_path):
    outcome = LAMA_FIRST._outcome(fd.SUCCESS, tmp_path, "", "", "h", 0.5, 60.0)
    assert isinstance(outcome, PlannerFailure) and "no plan file" in outcome.detail


def test_planner_leaves_no_temporary_directory(world_4_1, tmp_path, monkeypatch):
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", None)
    assert isinstance(LAMA_FIRST.plan(build_problem(world_4_1)), PlanFound)
    assert list(tmp_path.iterdir()) == []


def test_a_component_no_order_wants_is_put_down_at_a_transfer_point_not_where_the_robot_stopped():
    """A robot caught between locations with a component on board that no order names any more (its order
    was cancelled or moved): the new plan unloads it where someone works, never at the robot's pose or a dock."""
    from orchestrator.planning.tiered import OptimalFirst
    from orchestrator.planning.world import Component, Location, Order, Robot, complete_roads
    from tests.planning.planning_lab import LAB_LOCATIONS, lab_world

    locations = (*LAB_LOCATIONS, Location("idmind_pose", 5.0, 5.0, transfers=False))
    world = lab_world(
        locations=locations,
        roads=complete_roads(locations),
        robots=(Robot("idmind", "idmind_pose", docked=False, carrying="box_9"),),
        components=(Component("box_1", "box", "warehouse_1"), Component("box_9", "box", None)),
        orders=(Order("order_1", "workstation_1", component="box_1"),),
    )
    text = build_problem(world).problem_text
    assert "(transfer-point warehouse_1)" in text and "(transfer-point idmind_pose)" not in text
    assert "(transfer-point dock)" not in text
    outcome = solve(build_problem(world), OptimalFirst())
    assert isinstance(outcome, PlanFound)
    transfers = [a for a in outcome.actions if a[0] in ("wait_until_loading", "wait_until_unload")]
    assert ("wait_until_unload", "workstation_1", "box_1", "idmind") in transfers
    assert any(a[0] == "wait_until_unload" and a[2] == "box_9" for a in transfers)
    assert all(a[1] not in ("idmind_pose", "dock") for a in transfers), transfers
