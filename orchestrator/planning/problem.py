"""PDDL problem text for the amr_logistics domain, generated from a WorldState.

Output is deterministic (sorted, no set order leaks), so the same world gives the
same text and the same input hash. Orders by component type are bound to concrete
components here (nearest by road, then by name); the planner only sees named goals,
and only the components they name or a robot carries (`needed_components`).
It does not run a planner or parse anything: see `pddl_check.py` and `planners.py`.
"""

from __future__ import annotations

import functools
import hashlib
from collections.abc import Mapping
from dataclasses import dataclass, replace
from types import MappingProxyType

import networkx as nx

from orchestrator.errors import PlanningError
from orchestrator.planning.world import HIGH_PRIORITY, Location, Order, Road, WorldState
from orchestrator.resources import data_path

DOMAIN_NAME = "amr_logistics"
#: Road lengths in metres become integer costs in decimetres (Fast Downward wants integers).
COST_PER_METRE = 10
#: How moves are encoded: one `road` fact per corridor, or one per pair of locations
#: connected by corridors, as long as the shortest way between them.
ROADS = "roads"
SHORTEST_PATHS = "shortest-paths"
MOVE_ENCODINGS = (ROADS, SHORTEST_PATHS)


@dataclass(frozen=True, slots=True)
class Delivery:
    """One component that must end at `destination`, for order `order_id`."""

    order_id: str
    component: str
    destination: str
    priority: str


@dataclass(frozen=True, slots=True)
class PlanningTask:
    """A domain and a problem ready for a planner, with where they came from."""

    domain_text: str
    problem_text: str
    domain_file: str
    world: WorldState
    deliveries: tuple[Delivery, ...]
    moves: str = ROADS

    @property
    def input_hash(self) -> str:
        return input_hash(self.domain_text, self.problem_text)

    @property
    def problem_file(self) -> str:
        """How errors name the generated problem (it exists only in memory)."""
        return f"<problem {self.world.name}>"


def input_hash(domain_text: str, problem_text: str) -> str:
    """sha256 of domain and problem text: what a recorded plan was computed from."""
    digest = hashlib.sha256()
    digest.update(domain_text.encode())
    digest.update(b"\0")
    digest.update(problem_text.encode())
    return digest.hexdigest()


def domain_file() -> str:
    return str(data_path("domains", DOMAIN_NAME, "domain.pddl"))


def build_task(world: WorldState, domain_path: str | None = None, *, moves: str = ROADS) -> PlanningTask:
    """The planning task for `world` against the shipped (or the given) domain file.

    `moves` is ROADS (a move per corridor) or SHORTEST_PATHS (a move between any two
    connected locations, costing the shortest way by road: a move_base goal the
    robot's navigation finds its own path to).
    """
    if moves not in MOVE_ENCODINGS:
        raise PlanningError(f"moves must be one of {MOVE_ENCODINGS}, got {moves!r}")
    path = domain_path or domain_file()
    try:
        with open(path, encoding="utf-8") as handle:
            domain_text = handle.read()
    except OSError as exc:
        raise PlanningError(f"cannot read PDDL domain {path}: {exc.strerror}") from None
    deliveries = resolve_orders(world)
    return PlanningTask(
        domain_text=domain_text,
        problem_text=problem_text(world, deliveries, moves),
        domain_file=path,
        world=world,
        deliveries=deliveries,
        moves=moves,
    )


def road_graph(world: WorldState) -> nx.Graph:
    graph = nx.Graph()
    graph.add_nodes_from(sorted(loc.name for loc in world.locations))
    for (a, b), length in sorted(world.road_lengths().items()):
        graph.add_edge(a, b, length=length)
    return graph


def resolve_orders(world: WorldState) -> tuple[Delivery, ...]:
    """Bind every order to components; a type order takes the nearest free ones by road."""
    taken: dict[str, str] = {}
    deliveries: list[Delivery] = []
    # named components first, so a type order never takes one that is ordered by name
    named = [o for o in world.orders if o.component is not None]
    typed = [o for o in world.orders if o.component is None]
    for order in named:
        assert order.component is not None
        _take(taken, order.component, order)
        deliveries.append(_delivery(order, order.component))
    carried_by = {r.carrying: r.location for r in world.robots if r.carrying}
    for order in typed:
        distance = road_distances(world.locations, world.roads, order.destination)
        candidates = []
        for comp in world.components:
            if comp.component_type != order.component_type or comp.name in taken:
                continue
            where = comp.location if comp.location is not None else carried_by[comp.name]
            if comp.location == order.destination or where not in distance:
                continue
            candidates.append((distance[where], comp.name))
        candidates.sort()
        if len(candidates) < order.quantity:
            raise PlanningError(
                f"order {order.order_id!r}: {order.quantity} x {order.component_type!r} wanted at "
                f"{order.destination!r}, only {len(candidates)} reachable elsewhere"
            )
        for _, name in candidates[: order.quantity]:
            _take(taken, name, order)
            deliveries.append(_delivery(order, name))
    return tuple(deliveries)


def _take(taken: dict[str, str], component: str, order: Order) -> None:
    if component in taken:
        raise PlanningError(
            f"order {order.order_id!r}: component {component!r} is already ordered by {taken[component]!r}"
        )
    taken[component] = order.order_id


def _delivery(order: Order, component: str) -> Delivery:
    return Delivery(order.order_id, component, order.destination, order.priority)


def move_lengths(world: WorldState, moves: str = ROADS) -> dict[tuple[str, str], float]:
    """Length of every directed move the problem allows."""
    if moves == ROADS:
        return world.road_lengths()
    keep = used_locations(world)
    lengths: dict[tuple[str, str], float] = {}
    for source in sorted(keep):
        for destination, length in road_distances(world.locations, world.roads, source).items():
            if destination != source and destination in keep:
                lengths[(source, destination)] = length
    return lengths


@functools.lru_cache(maxsize=4096)
def road_distances(locations: tuple[Location, ...], roads: tuple[Road, ...], source: str) -> Mapping[str, float]:
    """Shortest road distance from `source` to every location it reaches (nearest first).

    Kept per road network: a fleet's map changes rarely and each plan asks the same
    sources again (a warehouse's all-pairs search took seconds a plan).
    """
    graph = _road_network(locations, roads)
    if source not in graph:
        return MappingProxyType({})
    return MappingProxyType(nx.single_source_dijkstra_path_length(graph, source, weight="length"))


@functools.lru_cache(maxsize=8)
def _road_network(locations: tuple[Location, ...], roads: tuple[Road, ...]) -> nx.Graph:
    return road_graph(WorldState(locations=locations, roads=roads, robots=()))


def used_locations(world: WorldState) -> frozenset[str]:
    """Locations a robot, component or order names; with shortest-path moves the others
    are only waypoints, already inside the move lengths, so the problem leaves them out."""
    return frozenset(
        [r.location for r in world.robots]
        + [c.location for c in world.components if c.location is not None]
        + [o.destination for o in world.orders]
    )


def needed_components(world: WorldState, deliveries: tuple[Delivery, ...]) -> WorldState:
    """The world with only the components a delivery names or a robot carries.

    In the amr_logistics domain nothing needs any other: goals and `must-precede` name
    delivered components only, and a load is never required to reach a goal. Leaving
    them out keeps every plan and the best cost, and makes the task the planner
    grounds small (a replan in the lab: 1 box instead of 30, a fifth of the operators).
    """
    keep = {d.component for d in deliveries} | {r.carrying for r in world.robots if r.carrying}
    return replace(world, components=tuple(c for c in world.components if c.name in keep))


def problem_text(world: WorldState, deliveries: tuple[Delivery, ...], moves: str = ROADS) -> str:
    """The PDDL problem: objects, initial state, goals and the total-cost metric."""
    world = needed_components(world, deliveries)
    locations = sorted(loc.name for loc in world.locations)
    if moves == SHORTEST_PATHS:
        locations = sorted(used_locations(world))
    robots = sorted(r.name for r in world.robots)
    components = sorted(c.name for c in world.components)
    init: list[str] = []
    for robot in sorted(world.robots, key=lambda r: r.name):
        init.append(f"(robot-at {robot.name} {robot.location})")
        init.append(f"({'docked' if robot.docked else 'undocked'} {robot.name})")
        if robot.carrying:
            init.append(f"(carrying {robot.name} {robot.carrying})")
        else:
            init.append(f"(hand-empty {robot.name})")
    for comp in sorted(world.components, key=lambda c: c.name):
        if comp.location is not None:
            init.append(f"(component-at {comp.name} {comp.location})")
    listed = set(locations)
    for loc in sorted(world.locations, key=lambda loc: loc.name):
        if loc.transfers and loc.name in listed:
            init.append(f"(transfer-point {loc.name})")
    for (a, b), length in sorted(move_lengths(world, moves).items()):
        init.append(f"(road {a} {b})")
        init.append(f"(= (road-length {a} {b}) {road_cost(length)})")
    ordered = sorted(deliveries, key=lambda d: d.component)
    for d in ordered:
        init.append(f"(order-destination {d.component} {d.destination})")
    high = [d.component for d in ordered if d.priority == HIGH_PRIORITY]
    low = [d.component for d in ordered if d.priority != HIGH_PRIORITY]
    for h in high:
        for o in low:
            init.append(f"(must-precede {h} {o})")
    init.append("(= (total-cost) 0)")
    goals = [f"(component-at {d.component} {d.destination})" for d in ordered]
    if world.dock_at_end:
        goals += [f"(docked {r})" for r in robots]
    lines = [
        f"(define (problem {world.name})",
        f"  (:domain {DOMAIN_NAME})",
        "  (:objects",
        _typed("location", locations),
        _typed("robot", robots),
        _typed("component", components),
        "  )",
        "  (:init",
        *(f"    {fact}" for fact in init),
        "  )",
        "  (:goal (and",
        *(f"    {goal}" for goal in goals),
        "  ))",
        "  (:metric minimize (total-cost))",
        ")",
        "",
    ]
    return "\n".join(line for line in lines if line is not None)


def road_cost(length: float) -> int:
    return max(1, round(length * COST_PER_METRE))


def _typed(type_name: str, names: list[str]) -> str | None:
    if not names:
        return None
    return f"    {' '.join(names)} - {type_name}"
