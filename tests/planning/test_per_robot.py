import pytest

from orchestrator.planning.fast_downward import LAMA_FIRST
from orchestrator.planning.manager import build_problem, check_task, make_plan, solve
from orchestrator.planning.outcomes import NoPlanFound, PlanFound
from orchestrator.planning.per_robot import PerRobot, assign_deliveries, robot_world
from orchestrator.planning.problem import resolve_orders
from orchestrator.planning.synthetic import synthetic_world
from orchestrator.planning.validate import check_plan
from orchestrator.planning.world import HIGH_PRIORITY, Component, Location, Order, Road, Robot, WorldState


def _line_world(orders, robots=(Robot("r_left", "west"), Robot("r_right", "east"))):
    locs = (
        Location("west", 0, 0),
        Location("mid", 10, 0),
        Location("east", 20, 0),
        Location("w2", 0, 5),
        Location("e2", 20, 5),
    )
    return WorldState(
        locations=locs,
        roads=(Road("west", "mid"), Road("mid", "east"), Road("west", "w2"), Road("east", "e2")),
        robots=robots,
        components=(Component("bw", "box", "w2"), Component("be", "box", "e2")),
        orders=orders,
    )


def test_each_delivery_goes_to_the_nearer_robot():
    world = _line_world((Order("o1", "west", component="bw"), Order("o2", "east", component="be")))
    shares = assign_deliveries(world, resolve_orders(world))
    assert {r: [d.component for d in ds] for r, ds in shares.items()} == {"r_left": ["bw"], "r_right": ["be"]}


def test_assignment_is_deterministic():
    world = synthetic_world(5, 50, 50)
    deliveries = resolve_orders(world)
    assert assign_deliveries(world, deliveries) == assign_deliveries(world, deliveries)


def test_robot_world_keeps_only_that_robot_and_its_components():
    world = _line_world((Order("o1", "west", component="bw"), Order("o2", "east", component="be")))
    shares = assign_deliveries(world, resolve_orders(world))
    sub = robot_world(world, "r_left", shares["r_left"])
    assert [r.name for r in sub.robots] == ["r_left"] and [c.name for c in sub.components] == ["bw"]


def test_per_robot_plan_is_valid_for_the_whole_task():
    world = synthetic_world(3, 20, 30)
    task, outcome = make_plan(world, PerRobot(LAMA_FIRST))
    parsed = check_task(task)
    assert isinstance(outcome, PlanFound)
    assert check_plan(parsed.domain, parsed.problem, outcome.actions).valid
    assert outcome.planner == "per-robot(fast-downward:lama-first)"
    assert outcome.input_hash == task.input_hash


def test_priority_mix_with_several_robots_is_planned_whole():
    world = _line_world(
        (Order("o1", "west", component="bw", priority=HIGH_PRIORITY), Order("o2", "east", component="be"))
    )
    task, outcome = make_plan(world, PerRobot(LAMA_FIRST))
    parsed = check_task(task)
    assert check_plan(parsed.domain, parsed.problem, outcome.actions).valid
    unload_bw = outcome.actions.index(next(a for a in outcome.actions if a[0] == "wait_until_unload" and a[2] == "bw"))
    unload_be = outcome.actions.index(next(a for a in outcome.actions if a[0] == "wait_until_unload" and a[2] == "be"))
    assert unload_bw < unload_be


def test_a_robot_that_cannot_reach_its_share_names_itself():
    world = _line_world(
        (Order("o1", "west", component="bw"), Order("o2", "east", component="be")),
    ).without_roads(("east", "e2"))
    outcome = solve(build_problem(world), PerRobot(LAMA_FIRST))
    assert isinstance(outcome, NoPlanFound)
    assert outcome.reason.startswith("robot r_")


@pytest.mark.slow
def test_default_plan_manager_solves_5_robots_50_boxes_50_locations():
    world = synthetic_world(5, 50, 50)
    task, outcome = make_plan(world)
    parsed = check_task(task)
    assert isinstance(outcome, PlanFound)
    assert check_plan(parsed.domain, parsed.problem, outcome.actions).valid
    assert {a[-1] for a in outcome.actions} == {f"robot_{i}" for i in range(5)}


def test_road_encoding_plans_move_only_along_corridors():
    world = synthetic_world(2, 4, 12, seed=11)
    _, outcome = make_plan(world, moves="roads")
    moves = [(a[1], a[2]) for a in outcome.actions if a[0] == "move_base"]
    assert moves and all(pair in world.road_lengths() for pair in moves)


def test_shortest_path_moves_cost_the_way_by_road():
    from orchestrator.planning.problem import move_lengths, road_cost

    world = synthetic_world(1, 3, 12, seed=11)
    _task, outcome = make_plan(world)
    lengths = move_lengths(world, "shortest-paths")
    moves = [(a[1], a[2]) for a in outcome.actions if a[0] == "move_base"]
    others = len(outcome.actions) - len(moves)
    assert outcome.cost == sum(road_cost(lengths[m]) for m in moves) + others
