"""What a world event does to the world graph: a pure `world_delta(event, position)`.

The world model (`world.py`) and the SPARQL projection (`projection.py`) both
apply these deltas, so the world recovery sees and the world SPARQL answers are
the same fold of the log. It does not touch any store itself.

World events and their effect:
- WorldLoaded: the world is replaced by the Turtle text (blank nodes skolemised
  per position, so a rebuild yields the same triples).
- InventoryChanged: the component's known and expected locations are replaced
  by `location` (none: it is nowhere known).
- RobotStatusChanged: the robot's agent status is replaced; so does RobotServiceChanged (an operator
  taking a robot out of service or returning it: NonCandidate- / CandidateForMission).
- ComponentsReserved: the mission's reservations (`hist:mission/<id> amr:reserves on:<component>`)
  are replaced by the components named (none: released), with the event's log position
  (`amr:reservedAt`).
- ObservationRecorded, by `kind`: "pose"/"robot_location" {robot, location?, x?, y?, battery?,
  docked? (a pose report's docked state is taken in too)},
  "battery" {robot, level}, "docked" {robot, docked}, "carrying" {robot, components},
  "object_not_found" {component, location?}; other kinds change nothing.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any, NamedTuple

from pyoxigraph import BlankNode, Literal, NamedNode, RdfFormat, Triple, parse

from orchestrator.errors import ConfigurationError
from orchestrator.events import (
    ComponentsReserved,
    Event,
    InventoryChanged,
    ObservationRecorded,
    RobotServiceChanged,
    RobotStatusChanged,
    WorldLoaded,
)
from orchestrator.knowledge.terms import RDF_TYPE, amr, boolean, double, hist, integer, on

HAS_LOCATION = on("hasLocation")
EXPECTED_LOCATION = amr("expectedLocation")
AGENT_STATUS = amr("hasAgentStatus")
BATTERY = amr("batteryLevel")
DOCKED = amr("docked")
CARRIES = amr("carries")
RESERVES = amr("reserves")
RESERVED_AT = amr("reservedAt")
X = amr("xCoordinate")
Y = amr("yCoordinate")


class Statement(NamedTuple):
    """A triple as its three terms: what a delta adds, read as `.subject`, `.predicate`, `.object` as
    a pyoxigraph Triple is (building a Triple costs microseconds; a robot's pose adds two, several a second)."""

    subject: NamedNode
    predicate: NamedNode
    object: NamedNode | Literal


@dataclass(frozen=True, slots=True)
class WorldDelta:
    """Replace the whole world (`reset`), drop every (subject, predicate) in `remove`, then add `add`."""

    reset: bool = False
    remove: tuple[tuple[NamedNode, NamedNode], ...] = ()
    add: tuple[Triple | Statement, ...] = field(default_factory=tuple)

    @property
    def empty(self) -> bool:
        return not (self.reset or self.remove or self.add)


NO_CHANGE = WorldDelta()


def parse_world(turtle: str, position: int, source: str = "world") -> tuple[Triple, ...]:
    """The triples of a world's Turtle text, blank nodes replaced by `hist:genid/<position>/<n>`.

    Raises ConfigurationError naming the source and the parser's line/column.
    """
    return parse_rdf(turtle, RdfFormat.TURTLE, f"genid/{position}", source)


def parse_rdf(data: str | bytes, fmt: RdfFormat, skolem_base: str, source: str) -> tuple[Triple, ...]:
    """Triples of an RDF text with blank nodes skolemised in order as `hist:<skolem_base>/<n>`,
    so folding the same text twice yields the same triples."""
    names: dict[str, NamedNode] = {}

    def skolem(term: Any) -> Any:
        if isinstance(term, BlankNode):
            if term.value not in names:
                names[term.value] = hist(f"{skolem_base}/{len(names)}")
            return names[term.value]
        return term

    return tuple(
        Triple(skolem(t.subject), t.predicate, skolem(t.object)) if blank else t
        for t, blank in _parsed(data, fmt, source)
    )


@lru_cache(maxsize=16)
def _parsed(data: str | bytes, fmt: RdfFormat, source: str) -> tuple[tuple[Triple, bool], ...]:
    """The triples of an RDF text, each with whether it names a blank node (kept: every mission's
    WorldLoaded of a replayed log carries the same world, and building Triples is not cheap)."""
    try:
        quads = list(parse(data, fmt))
    except SyntaxError as exc:
        raise ConfigurationError(f"{source}: invalid {fmt.name}: {exc}") from None
    return tuple(
        (Triple(q.subject, q.predicate, q.object), isinstance(q.subject, BlankNode) or isinstance(q.object, BlankNode))
        for q in quads
    )


def world_delta(event: Event, position: int = 0) -> WorldDelta:
    """The change `event` makes to the current world; NO_CHANGE for non-world events."""
    if isinstance(event, ObservationRecorded):  # first: most world events are a robot's pose
        return _observation_delta(event.kind, event.data)
    if isinstance(event, WorldLoaded):
        return WorldDelta(reset=True, add=parse_world(event.turtle, position, f"world {event.name!r}"))
    if isinstance(event, InventoryChanged):
        component = on(event.component)
        add = [Statement(component, RDF_TYPE, on(event.component_type))]
        if event.location is not None:
            add.append(Statement(component, HAS_LOCATION, on(event.location)))
        return WorldDelta(remove=((component, HAS_LOCATION), (component, EXPECTED_LOCATION)), add=tuple(add))
    if isinstance(event, RobotStatusChanged):
        robot = on(event.robot)
        return WorldDelta(remove=((robot, AGENT_STATUS),), add=(Statement(robot, AGENT_STATUS, amr(event.status)),))
    if isinstance(event, RobotServiceChanged):  # an operator's word: the agent status follows it
        robot = on(event.robot)
        status = "CandidateForMission" if event.in_service else "NonCandidateForMission"
        return WorldDelta(remove=((robot, AGENT_STATUS),), add=(Statement(robot, AGENT_STATUS, amr(status)),))
    if isinstance(event, ComponentsReserved):
        mission = hist(f"mission/{event.mission_id}")
        add = tuple(Statement(mission, RESERVES, on(c)) for c in event.components)
        if add:  # where in the log it reserved them: of two plans holding one component the earlier keeps it
            add += (Statement(mission, RESERVED_AT, integer(position)),)
        return WorldDelta(remove=((mission, RESERVES), (mission, RESERVED_AT)), add=add)
    return NO_CHANGE


@lru_cache(maxsize=1024)
def _pose_keys(robot: NamedNode, battery: bool, docked: bool) -> tuple[tuple[NamedNode, NamedNode], ...]:
    """The keys a simulator's pose report replaces: x, y, and the battery and docked state it carries."""
    return ((robot, X), (robot, Y), *(((robot, BATTERY),) if battery else ()), *(((robot, DOCKED),) if docked else ()))


def _observation_delta(kind: str, data: dict[str, Any]) -> WorldDelta:
    if kind == "object_not_found" and "component" in data:
        component = on(str(data["component"]))
        return WorldDelta(remove=((component, HAS_LOCATION), (component, EXPECTED_LOCATION)))
    if "robot" not in data:
        return NO_CHANGE
    robot = on(str(data["robot"]))
    if kind in ("pose", "robot_location"):
        location, x, y, battery = data.get("location"), data.get("x"), data.get("y"), data.get("battery")
        if location is None and x is not None and y is not None:  # the simulator's pose, several a second
            docked = data.get("docked")
            docked = docked if isinstance(docked, bool) else None
            add = [Statement(robot, X, double(x)), Statement(robot, Y, double(y))]
            if battery is not None:
                add.append(Statement(robot, BATTERY, double(battery)))
            if docked is not None:
                add.append(Statement(robot, DOCKED, boolean(docked)))
            return WorldDelta(remove=_pose_keys(robot, battery is not None, docked is not None), add=tuple(add))
        remove: list[tuple[NamedNode, NamedNode]] = []
        add: list[Statement] = []
        if battery is not None:
            remove.append((robot, BATTERY))
            add.append(Statement(robot, BATTERY, double(battery)))
        if location is not None:
            remove.append((robot, HAS_LOCATION))
            add.append(Statement(robot, HAS_LOCATION, on(str(location))))
        if x is not None and y is not None:
            remove += [(robot, X), (robot, Y)]
            add += [Statement(robot, X, double(x)), Statement(robot, Y, double(y))]
        return WorldDelta(remove=tuple(remove), add=tuple(add))
    if kind == "battery" and "level" in data:
        return WorldDelta(remove=((robot, BATTERY),), add=(Statement(robot, BATTERY, double(data["level"])),))
    if kind == "docked" and "docked" in data:
        return WorldDelta(remove=((robot, DOCKED),), add=(Statement(robot, DOCKED, boolean(bool(data["docked"]))),))
    if kind == "carrying":
        items = tuple(Statement(robot, CARRIES, on(str(c))) for c in data.get("components", ()))
        return WorldDelta(remove=((robot, CARRIES),), add=items)
    return NO_CHANGE
