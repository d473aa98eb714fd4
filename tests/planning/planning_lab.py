"""The lab of Fig. 11 and the worlds of case studies 4.1 and 4.2, built from plain Python."""

from __future__ import annotations

from orchestrator.planning.world import (
    HIGH_PRIORITY,
    Component,
    Location,
    Order,
    Robot,
    WorldState,
    complete_roads,
)

LAB_LOCATIONS = (
    Location("dock", 0, 0, transfers=False),
    Location("warehouse_1", 8, 6),
    Location("warehouse_2", 8, -6),
    Location("workstation_1", 2, 8),
    Location("workstation_2", 4, 3),
    Location("workstation_3", 12, 2),
)


def lab_world(**changes) -> WorldState:
    """The lab with idmind docked at the dock and box_1 at warehouse_1 (no orders)."""
    fields = dict(
        locations=LAB_LOCATIONS,
        roads=complete_roads(LAB_LOCATIONS),
        robots=(Robot("idmind", "dock", docked=True),),
        components=(Component("box_1", "box", "warehouse_1"),),
        orders=(),
        name="case_4_1",
    )
    fields.update(changes)
    return WorldState(**fields)


def case_4_1() -> WorldState:
    """Sec. 4.1: box_1 at warehouse_1, ordered to workstation_1 (the plan of Fig. 6)."""
    return lab_world(orders=(Order("order_1", "workstation_1", component="box_1"),))


def case_4_1_replanned() -> WorldState:
    """Sec. 4.1 after ObjectNotFound: the box comes from workstation_2 (the plan of Fig. 15)."""
    return case_4_1().with_component_at("box_1", "workstation_2")


def closed_warehouse_1(world: WorldState) -> WorldState:
    return world.without_roads(*[(loc.name, "warehouse_1") for loc in LAB_LOCATIONS])


def case_4_2() -> WorldState:
    """Sec. 4.2: warehouse_1 cut off, a HighPriority cylinder from warehouse_2 to workstation_2
    and the box from workstation_2 to workstation_1 (the plan of Fig. 16)."""
    world = lab_world(
        components=(
            Component("box_1", "box", "workstation_2"),
            Component("cylinder_1", "cylinder", "warehouse_2"),
        ),
        orders=(
            Order("order_1", "workstation_1", component="box_1"),
            Order("order_2", "workstation_2", component_type="cylinder", priority=HIGH_PRIORITY),
        ),
        name="case_4_2",
    )
    return closed_warehouse_1(world)
