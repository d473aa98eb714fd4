"""The planning problem's world state, built from the world model and the mission's state.

Locations and coordinates come from the world model (the log's fold of the
world); roads join every pair of locations (the robot finds its own path; the
simulator's map decides what is passable) except those to locations the mission
has learnt are cut off. The robot is where the world model last saw it: at a
location when within 0.5 m of it, else at a pseudo-location `<robot>_pose`.
"""

from __future__ import annotations

from collections.abc import Mapping

from orchestrator import fmath
from orchestrator.knowledge.world import WorldModel
from orchestrator.mission.energy import DOCKING_STATION
from orchestrator.mission.state import MissionState
from orchestrator.planning import Component, Location, Robot, WorldState, complete_roads

#: How near a location the robot must be to count as at it (the simulator's own tolerance).
AT_LOCATION = 0.5


def pose_location(robot: str) -> str:
    """The name of the pseudo-location standing for a robot caught between two locations."""
    return f"{robot}_pose"


def robot_location(world: WorldModel, state: MissionState) -> tuple[str, tuple[float, float]]:
    """The robot's location (its pose's pseudo-location when it is at none) and its position."""
    robot = world.robot(state.robot)
    if robot.x is not None and robot.y is not None:
        xy = (robot.x, robot.y)
    elif robot.location is not None:
        xy = world.coordinates(robot.location)
    else:
        xy = (0.0, 0.0)
    if robot.location is not None and robot.x is None:
        return robot.location, xy
    nearest = min(world.locations(), key=lambda loc: (fmath.hypot(loc.x - xy[0], loc.y - xy[1]), loc.name))
    if fmath.hypot(nearest.x - xy[0], nearest.y - xy[1]) <= AT_LOCATION:
        return nearest.name, xy
    return pose_location(state.robot), xy


def planning_world(world: WorldModel, state: MissionState, loads: Mapping[str, str] | None = None) -> WorldState:
    """The WorldState for planning the mission's open orders from where the robot is now.

    `loads` (component -> location) are the loads of a plan kept as it is (a repair, an operator's
    retry): each is in the world where that plan loads it, whatever the mission believes of it.
    """
    loads = loads or {}
    locations = [
        Location(loc.name, loc.x, loc.y, transfers=loc.kind != DOCKING_STATION)
        for loc in sorted(world.locations(), key=lambda l: l.name)
    ]
    here, xy = robot_location(world, state)
    if here == pose_location(state.robot):
        locations.append(Location(here, round(xy[0], 3), round(xy[1], 3), transfers=False))
    cut_off = set(state.unreachable)
    roads = tuple(r for r in complete_roads(locations) if r.a not in cut_off and r.b not in cut_off)
    orders = state.open_orders()
    wanted_types = {o.component_type for o in orders}
    wanted_names = {o.component for o in orders if o.component}
    carried = set(state.carrying)
    places = {loc.name for loc in locations}
    held_elsewhere = world.reserved_by_others(state.mission_id)
    components = []
    for c in world.components():
        if c.name in loads and c.name not in carried:
            components.append(Component(c.name, c.type, loads[c.name]))
            continue
        if c.name in held_elsewhere and c.name not in wanted_names and c.name not in carried:
            continue  # another mission's plan loads it
        if c.name in state.missing and c.name not in carried:
            continue
        if c.name not in wanted_names and c.type not in wanted_types and c.name not in carried:
            continue
        location = None if c.name in carried else c.believed_location
        if c.name not in carried and location not in places:
            continue  # nowhere known, or on another robot: out of this robot's reach
        components.append(Component(c.name, c.type, location))
    carrying = state.carrying[0] if state.carrying else None
    return WorldState(
        locations=tuple(locations),
        roads=roads,
        robots=(Robot(state.robot, here, docked=state.docked, carrying=carrying),),
        components=tuple(sorted(components, key=lambda c: c.name)),
        orders=tuple(o.planning_order() for o in orders),
        dock_at_end=True,
        name=f"{state.mission_id}_problem",
    )
