"""The planner's travel estimate of a task: world-model distances from where a robot starts, order by order.

An order is fetched from its named component's location, else from the nearest location
holding an unreserved component of its type, and brought to its destination; the next
order starts there. Straight-line distances (Eq. (1)'s), computed with `fmath.hypot`, so
the estimate is the same on every machine. It plans nothing (`planning/`).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

from orchestrator import fmath
from orchestrator.knowledge.world import WorldModel

Point = tuple[float, float]


@dataclass(frozen=True, slots=True)
class TravelMap:
    """What the estimate needs of the world: each location's coordinates and where each component is."""

    locations: Mapping[str, Point]
    #: component -> (type, believed location)
    components: Mapping[str, tuple[str, str | None]]

    @classmethod
    def of(cls, world: WorldModel) -> TravelMap:
        return cls(
            {loc.name: (loc.x, loc.y) for loc in world.locations()},
            {c.name: (c.type, c.believed_location) for c in world.components()},
        )

    def pickup(self, order: Mapping[str, object], at: Point, reserved: Iterable[str] = ()) -> str | None:
        """Where `order` is fetched from when the robot stands at `at` (None: nowhere known)."""
        named = order.get("component")
        if named:
            found = self.components.get(str(named))
            return None if found is None else found[1]
        kind = order.get("component_type")
        taken = set(reserved)
        best: tuple[float, str] | None = None
        for name in sorted(self.components):
            ctype, loc = self.components[name]
            if ctype != kind or loc is None or name in taken or loc not in self.locations:
                continue
            if loc == order.get("destination"):
                continue  # already where it is wanted: not a source
            d = _distance(at, self.locations[loc])
            if best is None or (d, loc) < best:
                best = (d, loc)
        return None if best is None else best[1]

    def estimate(
        self, start: Point, orders: Sequence[Mapping[str, object]], reserved: Iterable[str] = ()
    ) -> tuple[float, Point] | None:
        """(travel in m, where the robot ends) for doing `orders` in turn from `start`; None: an order
        has no known source or destination."""
        at, total = start, 0.0
        reserved = tuple(reserved)
        for order in orders:
            source = self.pickup(order, at, reserved)
            dest = self.locations.get(str(order.get("destination")))
            if source is None or source not in self.locations or dest is None:
                return None
            src = self.locations[source]
            total += _distance(at, src) + _distance(src, dest)
            at = dest
        return total, at


@dataclass(frozen=True, slots=True)
class TaskRoute:
    """A task as a batch plans it: where it begins (its first pickup), where it ends, and its own travel."""

    entry: Point
    exit: Point
    internal: float


def task_route(
    travel: TravelMap, orders: Sequence[Mapping[str, object]], reserved: Iterable[str] = ()
) -> TaskRoute | None:
    """The task's route whoever does it: a component named by type is fetched from the source nearest its
    destination (a batch cannot know who comes from where). None: an order has no known source."""
    first_dest = travel.locations.get(str(orders[0].get("destination"))) if orders else None
    if first_dest is None:
        return None
    source = travel.pickup(orders[0], first_dest, reserved)
    if source is None or source not in travel.locations:
        return None
    entry = travel.locations[source]
    done = travel.estimate(entry, orders, reserved)
    if done is None:
        return None
    return TaskRoute(entry, done[1], done[0])


def distance(a: Point, b: Point) -> float:
    """Straight-line distance between two points (`fmath.hypot`: the same on every machine)."""
    return _distance(a, b)


def _distance(a: Point, b: Point) -> float:
    return fmath.hypot(a[0] - b[0], a[1] - b[1])


__all__ = ["Point", "TaskRoute", "TravelMap", "distance", "task_route"]
