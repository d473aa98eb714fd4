"""The world state a planning problem is generated from: typed, validated, plain Python.

The knowledge area builds it from the ontology world model; tests build the lab of
Fig. 11 by hand. It deliberately holds no PDDL: `problem.py` turns it into text.
Names are PDDL object names (lowercase identifiers); a bad name or a dangling
reference raises PlanningError naming the field.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, replace
from typing import Any

from orchestrator import fmath
from orchestrator.errors import PlanningError

HIGH_PRIORITY = "HighPriority"
LOW_PRIORITY = "LowPriority"
PRIORITIES = (HIGH_PRIORITY, LOW_PRIORITY)

_NAME = re.compile(r"[a-z][a-z0-9_\-]*\Z")


@dataclass(frozen=True, slots=True)
class Location:
    name: str
    x: float
    y: float
    #: A component may be loaded or unloaded here: not at a docking station, nor at the pose
    #: pseudo-location of a robot caught between two locations (nobody works there).
    transfers: bool = True


@dataclass(frozen=True, slots=True)
class Road:
    """An undirected corridor between two locations; `length` defaults to the straight line."""

    a: str
    b: str
    length: float | None = None


@dataclass(frozen=True, slots=True)
class Robot:
    name: str
    location: str
    docked: bool = True
    carrying: str | None = None


@dataclass(frozen=True, slots=True)
class Component:
    """A transportable component; `location` is None while a robot carries it."""

    name: str
    component_type: str
    location: str | None


@dataclass(frozen=True, slots=True)
class Order:
    """Bring `component` (or `quantity` components of `component_type`) to `destination`."""

    order_id: str
    destination: str
    component: str | None = None
    component_type: str | None = None
    quantity: int = 1
    priority: str = LOW_PRIORITY

    @classmethod
    def from_payload(cls, payload: Mapping[str, Any]) -> Order:
        """An order from a GoalAccepted/OrderAdded dict; keys planning does not use are ignored.

        With a named `component` the type and quantity in the dict are informative only.
        """
        missing = [key for key in ("order_id", "destination") if key not in payload]
        if missing:
            raise PlanningError(f"order {dict(payload)!r}: missing {', '.join(missing)}")
        component = payload.get("component")
        return cls(
            order_id=str(payload["order_id"]),
            destination=str(payload["destination"]),
            component=component,
            component_type=None if component else payload.get("component_type"),
            quantity=1 if component else int(payload.get("quantity", 1)),
            priority=str(payload.get("priority", LOW_PRIORITY)),
        )


@dataclass(frozen=True, slots=True)
class WorldState:
    """Everything the plan_manager needs to write a PDDL problem.

    Closed corridors are simply roads left out (see `without_roads`). With
    `dock_at_end`, every robot must end docked, as the plan of Fig. 6 does.
    """

    locations: tuple[Location, ...]
    roads: tuple[Road, ...]
    robots: tuple[Robot, ...]
    components: tuple[Component, ...] = ()
    orders: tuple[Order, ...] = ()
    dock_at_end: bool = True
    name: str = "amr_problem"

    def __post_init__(self) -> None:
        _validate(self)

    def location(self, name: str) -> Location:
        for loc in self.locations:
            if loc.name == name:
                return loc
        raise PlanningError(f"world state: no location {name!r}")

    def road_lengths(self) -> dict[tuple[str, str], float]:
        """Length of every directed road (both directions of each corridor)."""
        lengths: dict[tuple[str, str], float] = {}
        for road in self.roads:
            length = road.length
            if length is None:
                a, b = self.location(road.a), self.location(road.b)
                length = fmath.hypot(a.x - b.x, a.y - b.y)
            lengths[(road.a, road.b)] = length
            lengths[(road.b, road.a)] = length
        return lengths

    def object_names(self) -> frozenset[str]:
        """Every name the world knows: locations, robots, components."""
        return frozenset(
            [loc.name for loc in self.locations] + [r.name for r in self.robots] + [c.name for c in self.components]
        )

    def without_roads(self, *pairs: tuple[str, str]) -> WorldState:
        """The same world with the corridors between the given location pairs closed."""
        closed = {frozenset(p) for p in pairs}
        return replace(self, roads=tuple(r for r in self.roads if frozenset((r.a, r.b)) not in closed))

    def with_orders(self, *orders: Order) -> WorldState:
        return replace(self, orders=tuple(orders))

    def with_component_at(self, component: str, location: str | None) -> WorldState:
        comps = tuple(replace(c, location=location) if c.name == component else c for c in self.components)
        return replace(self, components=comps)


def complete_roads(locations: Iterable[Location]) -> tuple[Road, ...]:
    """A corridor between every pair of locations, each as long as the straight line."""
    locs = list(locations)
    return tuple(Road(a.name, b.name) for i, a in enumerate(locs) for b in locs[i + 1 :])


def _validate(world: WorldState) -> None:
    seen: dict[str, str] = {}
    kinds: tuple[tuple[str, tuple[Any, ...]], ...] = (
        ("locations", world.locations),
        ("robots", world.robots),
        ("components", world.components),
    )
    for kind, items in kinds:
        for index, item in enumerate(items):
            where = f"world state {kind}[{index}].name"
            if not isinstance(item.name, str) or not _NAME.match(item.name):
                raise PlanningError(f"{where}: {item.name!r} is not a PDDL name (lowercase letter, then a-z 0-9 _ -)")
            if item.name in seen:
                raise PlanningError(f"{where}: {item.name!r} is already used by {seen[item.name]}")
            seen[item.name] = kind
    locations = {loc.name for loc in world.locations}
    components = {c.name for c in world.components}
    for index, road in enumerate(world.roads):
        for end in (road.a, road.b):
            if end not in locations:
                raise PlanningError(f"world state roads[{index}]: unknown location {end!r}")
        if road.a == road.b:
            raise PlanningError(f"world state roads[{index}]: a road from {road.a!r} to itself")
        if road.length is not None and not road.length > 0:
            raise PlanningError(f"world state roads[{index}].length: must be > 0, got {road.length}")
    carried: dict[str, str] = {}
    for index, robot in enumerate(world.robots):
        if robot.location not in locations:
            raise PlanningError(f"world state robots[{index}].location: unknown location {robot.location!r}")
        if robot.carrying is not None:
            if robot.carrying not in components:
                raise PlanningError(f"world state robots[{index}].carrying: unknown component {robot.carrying!r}")
            carried[robot.carrying] = robot.name
    for index, comp in enumerate(world.components):
        if comp.location is None and comp.name not in carried:
            raise PlanningError(
                f"world state components[{index}]: {comp.name!r} has no location and no robot carries it"
            )
        if comp.location is not None and comp.location not in locations:
            raise PlanningError(f"world state components[{index}].location: unknown location {comp.location!r}")
        if comp.location is not None and comp.name in carried:
            raise PlanningError(
                f"world state components[{index}]: {comp.name!r} is at {comp.location!r} "
                f"and carried by {carried[comp.name]!r}"
            )
    order_ids: set[str] = set()
    for index, order in enumerate(world.orders):
        where = f"world state orders[{index}]"
        if order.order_id in order_ids:
            raise PlanningError(f"{where}.order_id: {order.order_id!r} is used twice")
        order_ids.add(order.order_id)
        if order.destination not in locations:
            raise PlanningError(f"{where}.destination: unknown location {order.destination!r}")
        if order.priority not in PRIORITIES:
            raise PlanningError(f"{where}.priority: {order.priority!r} is not one of {PRIORITIES}")
        if (order.component is None) == (order.component_type is None):
            raise PlanningError(f"{where}: give exactly one of component and component_type")
        if order.component is not None and order.component not in components:
            raise PlanningError(f"{where}.component: unknown component {order.component!r}")
        if order.component is not None and order.quantity != 1:
            raise PlanningError(f"{where}.quantity: an order for one named component has quantity 1")
        if order.quantity < 1:
            raise PlanningError(f"{where}.quantity: must be >= 1, got {order.quantity}")


__all__ = [
    "HIGH_PRIORITY",
    "LOW_PRIORITY",
    "Component",
    "Location",
    "Order",
    "Road",
    "Robot",
    "WorldState",
    "complete_roads",
]
