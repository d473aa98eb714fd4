import math

import pytest

from orchestrator.errors import PlanningError
from orchestrator.planning.world import Component, Location, Order, Road, Robot, WorldState
from tests.planning.planning_lab import LAB_LOCATIONS, closed_warehouse_1, lab_world


def test_lab_road_lengths_are_straight_lines_both_ways():
    lengths = lab_world().road_lengths()
    assert lengths[("dock", "warehouse_1")] == pytest.approx(10.0)
    assert lengths[("warehouse_1", "dock")] == pytest.approx(10.0)
    assert lengths[("workstation_2", "workstation_1")] == pytest.approx(math.hypot(2, 5))


def test_an_explicit_road_length_wins_over_the_straight_line():
    world = lab_world(roads=(Road("dock", "warehouse_1", length=25.0),))
    assert world.road_lengths() == {("dock", "warehouse_1"): 25.0, ("warehouse_1", "dock"): 25.0}


def test_closing_the_corridor_removes_every_road_to_warehouse_1():
    world = closed_warehouse_1(lab_world())
    assert not any("warehouse_1" in pair for pair in world.road_lengths())
    assert len(world.roads) == len(lab_world().roads) - (len(LAB_LOCATIONS) - 1)


def test_object_names_cover_locations_robots_and_components():
    assert lab_world().object_names() == {loc.name for loc in LAB_LOCATIONS} | {"idmind", "box_1"}


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"robots": (Robot("IdMind", "dock"),)}, "robots[0].name: 'IdMind' is not a PDDL name"),
        ({"robots": (Robot("dock", "dock"),)}, "robots[0].name: 'dock' is already used by locations"),
        ({"roads": (Road("dock", "nowhere"),)}, "roads[0]: unknown location 'nowhere'"),
        ({"roads": (Road("dock", "dock"),)}, "roads[0]: a road from 'dock' to itself"),
        ({"roads": (Road("dock", "warehouse_1", length=0),)}, "roads[0].length: must be > 0"),
        ({"robots": (Robot("idmind", "attic"),)}, "robots[0].location: unknown location 'attic'"),
        ({"robots": (Robot("idmind", "dock", carrying="box_9"),)}, "robots[0].carrying: unknown component 'box_9'"),
        ({"components": (Component("box_1", "box", None),)}, "components[0]: 'box_1' has no location"),
        ({"components": (Component("box_1", "box", "attic"),)}, "components[0].location: unknown location 'attic'"),
        ({"orders": (Order("o1", "attic", component="box_1"),)}, "orders[0].destination: unknown location 'attic'"),
        ({"orders": (Order("o1", "dock", component="box_9"),)}, "orders[0].component: unknown component 'box_9'"),
        ({"orders": (Order("o1", "dock"),)}, "orders[0]: give exactly one of component and component_type"),
        ({"orders": (Order("o1", "dock", component="box_1", priority="Urgent"),)}, "orders[0].priority: 'Urgent'"),
        ({"orders": (Order("o1", "dock", component_type="box", quantity=0),)}, "orders[0].quantity: must be >= 1"),
        ({"orders": (Order("o1", "dock", component="box_1", quantity=2),)}, "orders[0].quantity: an order for one"),
        (
            {"orders": (Order("o1", "dock", component="box_1"), Order("o1", "dock", component_type="box"))},
            "orders[1].order_id: 'o1' is used twice",
        ),
    ],
)
def test_bad_world_state_names_the_field(changes, message):
    with pytest.raises(PlanningError, match="world state " + _escape(message)):
        lab_world(**changes)


def test_a_component_both_carried_and_placed_is_rejected():
    with pytest.raises(PlanningError, match="'box_1' is at 'dock' and carried by 'idmind'"):
        WorldState(
            locations=(Location("dock", 0, 0),),
            roads=(),
            robots=(Robot("idmind", "dock", carrying="box_1"),),
            components=(Component("box_1", "box", "dock"),),
        )


def _escape(text: str) -> str:
    import re

    return re.escape(text)


def test_order_from_a_goal_accepted_payload():
    payload = {
        "order_id": "o1",
        "component_type": "box",
        "destination": "workstation_1",
        "quantity": 2,
        "priority": "HighPriority",
        "time_constraint": "TightSchedule",
    }
    assert Order.from_payload(payload) == Order(
        "o1", "workstation_1", component_type="box", quantity=2, priority="HighPriority"
    )


def test_order_payload_naming_a_component_plans_that_component():
    payload = {"order_id": "o1", "component": "box_1", "component_type": "box", "destination": "dock", "quantity": 10}
    assert Order.from_payload(payload) == Order("o1", "dock", component="box_1")


def test_order_payload_without_destination_is_named():
    with pytest.raises(PlanningError, match="missing destination"):
        Order.from_payload({"order_id": "o1", "component_type": "box"})
