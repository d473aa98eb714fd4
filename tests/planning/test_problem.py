import pytest

from orchestrator.errors import PlanningError
from orchestrator.planning.problem import ROADS, SHORTEST_PATHS, build_task, input_hash, resolve_orders
from orchestrator.planning.world import HIGH_PRIORITY, Component, Order, Robot
from tests.planning.planning_lab import closed_warehouse_1, lab_world


def test_same_world_gives_same_text_and_hash(world_4_2):
    first, second = build_task(world_4_2), build_task(world_4_2)
    assert first.problem_text == second.problem_text
    assert first.input_hash == second.input_hash == input_hash(first.domain_text, first.problem_text)


def test_hash_changes_with_the_problem(world_4_1, world_4_1_replanned):
    assert build_task(world_4_1).input_hash != build_task(world_4_1_replanned).input_hash


def test_problem_states_robot_component_and_goal(world_4_1):
    text = build_task(world_4_1).problem_text
    for fact in (
        "(robot-at idmind dock)",
        "(docked idmind)",
        "(hand-empty idmind)",
        "(component-at box_1 warehouse_1)",
        "(= (road-length dock warehouse_1) 100)",
        "(order-destination box_1 workstation_1)",
    ):
        assert fact in text
    goal = text[text.index("(:goal") :]
    assert "(component-at box_1 workstation_1)" in goal and "(docked idmind)" in goal


def test_undocked_robot_carrying_a_component():
    world = lab_world(
        robots=(Robot("idmind", "workstation_2", docked=False, carrying="box_1"),),
        components=(Component("box_1", "box", None),),
        orders=(Order("o1", "workstation_1", component="box_1"),),
        dock_at_end=False,
    )
    text = build_task(world).problem_text
    assert "(undocked idmind)" in text and "(carrying idmind box_1)" in text
    assert "hand-empty" not in text and "(docked idmind)" not in text


def test_high_priority_orders_precede_every_low_priority_one(world_4_2):
    text = build_task(world_4_2).problem_text
    assert "(must-precede cylinder_1 box_1)" in text
    assert "(must-precede box_1" not in text


def test_type_order_takes_the_nearest_component_by_road():
    world = lab_world(
        components=(
            Component("box_far", "box", "workstation_3"),
            Component("box_near", "box", "workstation_2"),
            Component("box_there", "box", "workstation_1"),
        ),
        orders=(Order("o1", "workstation_1", component_type="box", quantity=2),),
    )
    assert [d.component for d in resolve_orders(world)] == ["box_near", "box_far"]


def test_type_order_skips_components_ordered_by_name():
    world = lab_world(
        components=(Component("box_a", "box", "workstation_2"), Component("box_b", "box", "workstation_3")),
        orders=(
            Order("typed", "workstation_1", component_type="box"),
            Order("named", "dock", component="box_a"),
        ),
    )
    assert {d.order_id: d.component for d in resolve_orders(world)} == {"named": "box_a", "typed": "box_b"}


def test_type_order_without_enough_components_names_the_order():
    world = lab_world(orders=(Order("o7", "workstation_1", component_type="box", quantity=2),))
    with pytest.raises(PlanningError, match="order 'o7': 2 x 'box' wanted at 'workstation_1', only 1 reachable"):
        resolve_orders(world)


def test_type_order_ignores_unreachable_components():
    world = closed_warehouse_1(lab_world(orders=(Order("o1", "workstation_1", component_type="box"),)))
    with pytest.raises(PlanningError, match="only 0 reachable"):
        resolve_orders(world)


def test_two_orders_for_one_component_are_rejected():
    world = lab_world(orders=(Order("o1", "workstation_1", component="box_1"), Order("o2", "dock", component="box_1")))
    with pytest.raises(PlanningError, match="component 'box_1' is already ordered by 'o1'"):
        resolve_orders(world)


def test_road_encoding_keeps_only_corridors(world_4_2):
    text = build_task(world_4_2, moves=ROADS).problem_text
    assert "warehouse_1" in text  # still an object
    assert "(road dock warehouse_1)" not in text


def test_shortest_path_encoding_costs_the_way_round_and_leaves_out_waypoints():
    from orchestrator.planning.world import Location, Road, WorldState

    world = WorldState(
        locations=(Location("a", 0, 0), Location("b", 3, 0), Location("c", 3, 4)),
        roads=(Road("a", "b"), Road("b", "c")),
        robots=(Robot("r", "a"),),
        components=(Component("x", "box", "a"),),
        orders=(Order("o", "c", component="x"),),
    )
    text = build_task(world, moves=SHORTEST_PATHS).problem_text
    assert "(= (road-length a c) 70)" in text  # 3 m + 4 m, not the 5 m straight line
    assert " b " not in text.split("(:init")[0] and "(road a b)" not in text


def test_unknown_move_encoding_is_rejected(world_4_1):
    with pytest.raises(PlanningError, match="moves must be one of"):
        build_task(world_4_1, moves="teleport")


def test_missing_domain_file_names_it(world_4_1, tmp_path):
    missing = tmp_path / "nope.pddl"
    with pytest.raises(PlanningError, match="cannot read PDDL domain .*nope.pddl"):
        build_task(world_4_1, str(missing))


def test_priority_constant_is_the_ontology_name():
    assert HIGH_PRIORITY == "HighPriority"


def test_components_no_order_names_and_no_robot_carries_are_left_out():
    idle = (Component("box_idle", "box", "workstation_3"), Component("box_idle_2", "box", "warehouse_2"))
    world = lab_world(
        robots=(Robot("idmind", "workstation_2", docked=False, carrying="cylinder_1"),),
        components=(Component("box_1", "box", "warehouse_1"), Component("cylinder_1", "cylinder", None), *idle),
        orders=(Order("o1", "workstation_1", component="box_1"),),
    )
    task = build_task(world, moves=SHORTEST_PATHS)
    objects = task.problem_text[: task.problem_text.index("(:init")]
    assert "box_1 cylinder_1 - component" in objects and "box_idle" not in task.problem_text
    # with shortest-path moves a location only an idle component stood at is a waypoint, too
    assert "workstation_3" not in objects and "warehouse_2" not in objects
    assert task.world == world  # the task keeps the whole world (plans are checked against it)


def test_leaving_idle_components_out_keeps_the_best_cost(monkeypatch):
    from orchestrator.planning import problem
    from orchestrator.planning.fast_downward import FastDownward
    from orchestrator.planning.manager import check_task, solve
    from orchestrator.planning.validate import check_plan

    world = lab_world(
        robots=(Robot("idmind", "workstation_2", docked=False, carrying="box_9"),),
        components=(
            Component("box_1", "box", "warehouse_1"),
            Component("box_9", "box", None),
            *(Component(f"box_{i}", "box", "workstation_2") for i in range(2, 8)),
        ),
        orders=(Order("o1", "workstation_1", component="box_1"),),
    )
    optimal = FastDownward(alias=None, search="astar(hmax())", label="astar-hmax")
    pruned = build_task(world)
    monkeypatch.setattr(problem, "needed_components", lambda world, deliveries: world)
    full = build_task(world)
    assert "box_5" in full.problem_text and "box_5" not in pruned.problem_text
    small, big = solve(pruned, optimal), solve(full, optimal)
    assert small.cost == big.cost
    parsed = check_task(full)
    assert check_plan(parsed.domain, parsed.problem, small.actions).valid
