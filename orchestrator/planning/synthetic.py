"""Seeded synthetic logistics worlds (robots, boxes, locations) for benchmarks and tests.

Locations are points in a square; each is joined to its nearest neighbours and the
graph is made connected with a minimum spanning tree, so moves must follow roads.
Every box has one order to another location. Same arguments, same world. Not a
model of any real site.
"""

from __future__ import annotations

import math
from random import Random

import networkx as nx

from orchestrator import fmath
from orchestrator.planning.world import Component, Location, Order, Road, Robot, WorldState


def synthetic_world(robots: int, boxes: int, locations: int, *, seed: int = 7, neighbours: int = 3) -> WorldState:
    """A world of `robots` docked robots at `dock`, `boxes` ordered boxes, `locations` places."""
    if locations < 2:
        raise ValueError("need at least two locations")
    rng = Random(seed)
    side = 4.0 * math.sqrt(locations)
    points = [Location("dock", 0.0, 0.0)] + [
        Location(f"loc_{i}", round(rng.uniform(0, side), 2), round(rng.uniform(0, side), 2))
        for i in range(1, locations)
    ]
    complete = nx.Graph()
    for i, a in enumerate(points):
        for b in points[i + 1 :]:
            complete.add_edge(a.name, b.name, length=fmath.hypot(a.x - b.x, a.y - b.y))
    edges: set[tuple[str, str]] = set()
    for a in points:
        nearest = sorted((complete[a.name][b.name]["length"], b.name) for b in points if b.name != a.name)[:neighbours]
        edges.update((min(a.name, b), max(a.name, b)) for _, b in nearest)
    edges.update((min(u, v), max(u, v)) for u, v in nx.minimum_spanning_edges(complete, weight="length", data=False))
    roads = tuple(Road(a, b) for a, b in sorted(edges))
    names = [p.name for p in points[1:]]
    components, orders = [], []
    for i in range(boxes):
        source = rng.choice(names)
        destination = rng.choice([n for n in names if n != source])
        components.append(Component(f"box_{i}", "box", source))
        orders.append(Order(f"order_{i}", destination, component=f"box_{i}"))
    return WorldState(
        locations=tuple(points),
        roads=roads,
        robots=tuple(Robot(f"robot_{i}", "dock", docked=True) for i in range(robots)),
        components=tuple(components),
        orders=tuple(orders),
        name=f"synthetic_{robots}r_{boxes}b_{locations}l",
    )
