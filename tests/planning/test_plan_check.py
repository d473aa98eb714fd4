from orchestrator.planning.manager import build_problem, check_task
from orchestrator.planning.problem import ROADS, SHORTEST_PATHS
from orchestrator.planning.validate import check_plan
from tests.paper_plans import FIG_6


def _parsed(world, moves=SHORTEST_PATHS):
    return check_task(build_problem(world, moves=moves))


def test_fig_6_plan_is_valid_and_costs_its_road_lengths(world_4_1):
    parsed = _parsed(world_4_1)
    check = check_plan(parsed.domain, parsed.problem, FIG_6)
    # 10 m + 6.32 m of road in decimetres, plus four 1-cost actions
    assert check == check.__class__(True, 100 + 63 + 4)


def test_plan_that_never_docks_misses_the_goal(world_4_1):
    parsed = _parsed(world_4_1)
    check = check_plan(parsed.domain, parsed.problem, FIG_6[:-1])
    assert not check.valid and check.error == "the goal does not hold after the last step"


def test_moving_while_docked_fails_with_the_step(world_4_1):
    parsed = _parsed(world_4_1)
    check = check_plan(parsed.domain, parsed.problem, FIG_6[1:])
    assert check.error == "step 0 (move_base dock warehouse_1 idmind): precondition does not hold"


def test_loading_where_the_box_is_not_fails(world_4_1_replanned):
    parsed = _parsed(world_4_1_replanned, ROADS)  # the box is at workstation_2 now
    check = check_plan(parsed.domain, parsed.problem, FIG_6)
    assert check.error == "step 2 (wait_until_loading warehouse_1 box_1 idmind): precondition does not hold"


def test_a_location_the_problem_left_out_is_named(world_4_1_replanned):
    parsed = _parsed(world_4_1_replanned)  # shortest-path moves: warehouse_1 is not needed
    check = check_plan(parsed.domain, parsed.problem, FIG_6)
    assert check.error == "step 1 (move_base dock warehouse_1 idmind): 'warehouse_1' is not an object of the problem"


def test_unknown_action_and_wrong_types_are_named(world_4_1):
    parsed = _parsed(world_4_1)
    assert check_plan(parsed.domain, parsed.problem, [("fly", "idmind")]).error == (
        "step 0 (fly idmind): the domain has no action 'fly'"
    )
    assert check_plan(parsed.domain, parsed.problem, [("undock", "box_1")]).error == (
        "step 0 (undock box_1): 'box_1' is not a robot"
    )
    assert "takes 1 arguments" in check_plan(parsed.domain, parsed.problem, [("undock",)]).error


def test_unloading_low_priority_before_high_priority_violates_the_order(world_4_2):
    parsed = _parsed(world_4_2)
    box_first = (
        ("undock", "idmind"),
        ("move_base", "dock", "workstation_2", "idmind"),
        ("wait_until_loading", "workstation_2", "box_1", "idmind"),
        ("move_base", "workstation_2", "workstation_1", "idmind"),
        ("wait_until_unload", "workstation_1", "box_1", "idmind"),
    )
    check = check_plan(parsed.domain, parsed.problem, box_first)
    assert check.error == "step 4 (wait_until_unload workstation_1 box_1 idmind): precondition does not hold"


def test_cylinder_then_box_satisfies_the_priority(world_4_2):
    parsed = _parsed(world_4_2)
    plan = (
        ("undock", "idmind"),
        ("move_base", "dock", "warehouse_2", "idmind"),
        ("wait_until_loading", "warehouse_2", "cylinder_1", "idmind"),
        ("move_base", "warehouse_2", "workstation_2", "idmind"),
        ("wait_until_unload", "workstation_2", "cylinder_1", "idmind"),
        ("wait_until_loading", "workstation_2", "box_1", "idmind"),
        ("move_base", "workstation_2", "workstation_1", "idmind"),
        ("wait_until_unload", "workstation_1", "box_1", "idmind"),
        ("dock", "idmind"),
    )
    assert check_plan(parsed.domain, parsed.problem, plan).valid


def test_moving_into_the_closed_warehouse_fails(world_4_2):
    parsed = _parsed(world_4_2, ROADS)
    plan = (("undock", "idmind"), ("move_base", "dock", "warehouse_1", "idmind"))
    assert not check_plan(parsed.domain, parsed.problem, plan).valid
