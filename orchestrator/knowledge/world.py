"""The world model the planner and recovery read: locations, components, minima, robots.

It is an in-memory pyoxigraph graph folded from world events (`world_delta.py`),
and it answers through SPARQL — counts through the paper's Listing 1, minima
through Listing 2 — so the paper's queries are the mechanism, not a mirror of it.
It never writes the event log; `from_store` only reads it.
"""

from __future__ import annotations

import functools
import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any
from urllib.parse import unquote

from pyoxigraph import DefaultGraph, Literal, NamedNode, Quad, RdfFormat, Store, Triple, Variable

from orchestrator import fmath
from orchestrator.errors import ConfigurationError
from orchestrator.events import Event, WorldLoaded
from orchestrator.knowledge.namespaces import HIST, PREFIXES
from orchestrator.knowledge.tbox import world_vocabulary_triples
from orchestrator.knowledge.terms import RDF_TYPE, RDFS_SUBCLASS_OF, amr, hist, local_name, on
from orchestrator.knowledge.world_delta import (
    AGENT_STATUS,
    BATTERY,
    CARRIES,
    DOCKED,
    EXPECTED_LOCATION,
    HAS_LOCATION,
    RESERVED_AT,
    RESERVES,
    WorldDelta,
    X,
    Y,
    parse_world,
    world_delta,
)
from orchestrator.resources import data_path

#: Listing 1 of the paper (its `{{ }}` are Python format escapes, as in the paper's code).
LISTING_1 = """PREFIX rdf: <http://www.w3.org/1999/02/22-rdf-syntax-ns#>
PREFIX on: <http://www.semanticweb.org/idmind#>
SELECT ?location (COUNT(?component) as ?count)
WHERE {{
    ?component rdf:type on:{component_type} .
    ?component on:hasLocation ?location .
}}
GROUP BY ?location
"""

#: Listing 2 of the paper; `location_class` is the class of the locations asked about.
LISTING_2 = """PREFIX rdf: <http://www.w3.org/1999/02/22-rdf-syntax-ns#>
PREFIX on: <http://www.semanticweb.org/idmind#>
SELECT ?component ?usage
WHERE {{
  ?component rdf:type on:{location_class} .
  ?component on:MinimumNumberComponets ?usage .
}}
"""

_VOCABULARY = hist("graph/vocabulary")
WORLD_STREAM = "world"

_LOCATIONS = """
SELECT ?loc ?kind ?x ?y WHERE {
  ?loc a ?kind . ?kind rdfs:subClassOf* on:location .
  ?loc amr:xCoordinate ?x ; amr:yCoordinate ?y .
} ORDER BY ?loc ?kind"""

_LOCATION_THINGS = """
SELECT DISTINCT ?loc WHERE { ?loc a ?kind . ?kind rdfs:subClassOf* on:location . }"""

_COMPONENTS = """
SELECT ?c ?type ?loc ?expected WHERE {
  ?c a ?type . ?type rdfs:subClassOf* on:component . FILTER(?type != on:component)
  OPTIONAL { ?c on:hasLocation ?loc }
  OPTIONAL { ?c amr:expectedLocation ?expected }
} ORDER BY ?c ?type"""

_MISSION_IRI = HIST + "mission/"
_RESERVATION_KEYS = frozenset({RESERVES, RESERVED_AT})


_KINDS = frozenset({RDF_TYPE, RDFS_SUBCLASS_OF})

#: Removals after which the graph is built again from its quads. pyoxigraph's in-memory store keeps a
#: removed quad (marked with the version that removed it) in the chains its lookups walk, and never drops
#: it: a robot whose pose was replaced n times costs every lookup of it about 0.04 us x n (1.7 ms after
#: 40k). Rebuilding the ~250 quads of a world costs about 0.3 ms.
_REBUILD_AFTER = 1_000
_MINIMUM_KEYS = _KINDS | {on("MinimumNumberComponets"), amr("minimumComponentType")}


@dataclass(slots=True)
class _Answer:
    """A question's answer kept until the world changes in a way that may alter it.

    A thing is among the answer's `members` only through a type or subclass triple, so
    a change of any of those drops it; a change of an `attributes` predicate drops it
    only when its subject is a member (a robot's new pose leaves the locations as they
    were).
    """

    attributes: frozenset[NamedNode]
    value: tuple | None = None
    members: frozenset[str] = frozenset()
    #: Whether a change of (subject, predicate) may alter the kept answer, by key, until the next keep.
    touches: dict[tuple[NamedNode, NamedNode], bool] = field(default_factory=dict)

    #: Members whose attributes changed since the answer was kept, where it can be mended (`mendable`).
    stale: set[NamedNode] = field(default_factory=set)

    def keep(self, value: tuple, members: Iterable[str]) -> tuple:
        self.value, self.members, self.touches, self.stale = value, frozenset(members), {}, set()
        return value

    def mendable(
        self, keys: Iterable[tuple[NamedNode, NamedNode]], kinds_kept: frozenset[tuple[NamedNode, NamedNode]]
    ) -> list[NamedNode] | None:
        """The members whose attributes `keys` change, when they change nothing else the answer depends
        on (no type or subclass triple but those of `kinds_kept`, which add nothing new); None otherwise."""
        subjects = []
        for subject, predicate in keys:
            if predicate in _KINDS:
                if (subject, predicate) in kinds_kept:
                    continue
                return None
            if predicate in self.attributes and _subject_name(subject) in self.members:
                subjects.append(subject)
        return subjects

    def changed_by(
        self, keys: Iterable[tuple[NamedNode, NamedNode]], kinds_kept: frozenset[tuple[NamedNode, NamedNode]]
    ) -> bool:
        """Whether changing the values of `keys` (subject, predicate) may alter the kept answer; the type
        and subclass keys of `kinds_kept` add only triples the graph holds, and change nothing."""
        touches = self.touches
        for key in keys:
            if key in kinds_kept:
                continue
            hit = touches.get(key)
            if hit is None:
                subject, predicate = key
                hit = touches[key] = predicate in _KINDS or (
                    predicate in self.attributes and _subject_name(subject) in self.members
                )
            if hit:
                return True
        return False


@functools.lru_cache(maxsize=4096)
def _subject_name(node: NamedNode) -> str:
    # A robot's pose names the same robot several times a second; each answer row names its terms.
    return local_name(node)


@dataclass(frozen=True, slots=True)
class Location:
    name: str
    kind: str
    x: float
    y: float


@dataclass(frozen=True, slots=True)
class Component:
    """`location` is where it is known to be (what Listing 1 counts); `expected_location` is
    where the inventory expects it without that being confirmed (box_1 of case study 4.1)."""

    name: str
    type: str
    location: str | None
    expected_location: str | None = None

    @property
    def believed_location(self) -> str | None:
        """Where a plan should go to fetch it: known, else expected."""
        return self.location or self.expected_location


@dataclass(frozen=True, slots=True)
class RobotState:
    name: str
    location: str | None
    docked: bool
    battery: float | None
    carrying: tuple[str, ...]
    status: str | None
    x: float | None = None
    y: float | None = None


@functools.lru_cache(maxsize=1)
def _vocabulary_quads() -> tuple[Quad, ...]:
    return tuple(Quad(t.subject, t.predicate, t.object, _VOCABULARY) for t in world_vocabulary_triples())


class WorldModel:
    """The current world as a fold of world events. Build with `lab()`, `from_turtle`, `from_store`."""

    def __init__(self) -> None:
        self._store = Store()
        # The world vocabulary (class hierarchy) sits in its own graph; world events
        # replace only the default graph. Queries see the union of both.
        self._store.extend(_vocabulary_quads())
        self.position = 0
        # The plan monitor asks for every component each tick, planning and recovery for the locations.
        self._components = _Answer(frozenset({HAS_LOCATION, EXPECTED_LOCATION}))
        self._locations = _Answer(frozenset({X, Y}))
        # The components answer and the believed location of each, by name, made from it.
        self._believed: tuple[tuple | None, Mapping[str, str | None]] = (None, MappingProxyType({}))
        # Value replacements not yet written to the graph, by (subject, predicate): a robot's
        # pose arrives several times a second and is rarely read, so only the newest is written.
        self._pending: dict[tuple[NamedNode, NamedNode], list[Triple]] = {}
        # Single values read from the graph since the last change (the valid-plan check asks each tick).
        self._values: dict[tuple[NamedNode, NamedNode], Any] = {}
        # Listing 2's answers and the component types a location keeps a minimum of, until one of the
        # properties they read (or a type or subclass) changes: recovery asks for them at every location.
        self._minima: dict[tuple[str, str], Any] = {}
        # Robots' states read since the last change (a mission asks for its robot at each start and step).
        self._robots: dict[str, RobotState | None] = {}
        # The reservations answer, until a reservation changes (the plan monitor asks each tick).
        self._reservations: Mapping[str, tuple[str, ...]] | None = None
        # What the reservations answer is made from: each reserving mission's reservedAt values and
        # components (None: ask the graph); and the missions whose reservations changed since.
        self._reserving: dict[object, tuple[tuple[object, ...], tuple[object, ...]]] | None = None
        self._reserving_stale: set[NamedNode] = set()
        #: Reads of the graph (every question but those answered from a kept answer).
        self.reads = 0
        # Quads removed from the graph since it was last built, and how many times it was rebuilt.
        self._removed = 0
        self.rebuilds = 0
        #: Bumped whenever a kept answer (components, locations) is dropped.
        self.answers_dropped = 0
        #: Bumped whenever the components answer is mended in place (a member's location changed).
        self.answers_mended = 0
        # The IRI of each member of the components answer that can be mended in place (one IRI, one row
        # per type); the others make a change ask the question again.
        self._component_iris: Mapping[str, NamedNode] = {}

    # -- building ---------------------------------------------------------------

    @classmethod
    def from_turtle(cls, turtle: str, source: str = "world") -> WorldModel:
        """A world model holding exactly the triples of `turtle`."""
        model = cls()
        model._apply_delta(WorldDelta(reset=True, add=parse_world(turtle, 0, source)))
        return model

    @classmethod
    def lab(cls) -> WorldModel:
        """The lab of Fig. 11 as shipped in `domains/lab/world.ttl`."""
        path = lab_world_path()
        return cls.from_turtle(path.read_text(encoding="utf-8"), str(path))

    @classmethod
    def from_store(
        cls, event_store, up_to_position: int | None = None, robots: Iterable[str] | None = None
    ) -> WorldModel:
        """The world as the log says at `up_to_position` (default: the newest event).

        Folds the `world` stream and the `robot-<id>` streams (of `robots` only, when given:
        what one mission's world model takes in) in position order.
        """
        model = cls()
        last = event_store.last_position() if up_to_position is None else up_to_position
        robot_streams = event_store.stream_ids("robot-") if robots is None else [f"robot-{r}" for r in robots]
        streams = [WORLD_STREAM, *robot_streams]
        recorded = sorted(
            (r for stream in streams for r in event_store.read_stream(stream) if r.position <= last),
            key=lambda r: r.position,
        )
        for item in recorded:
            model.apply(item.event, item.position)
        if not any(True for _ in model._graph().quads_for_pattern(None, None, None, DefaultGraph())):
            raise ConfigurationError(
                f"{event_store.url_for_display}: no WorldLoaded event up to position {last}; "
                "run `amrorch db upgrade` to load the lab world"
            )
        return model

    @classmethod
    def from_projection(cls, projection) -> WorldModel:
        """The current world held in a projection's world graph (no log read)."""
        from orchestrator.knowledge.projection import WORLD_GRAPH

        model = cls()
        model._store.extend(
            Quad(q.subject, q.predicate, q.object, DefaultGraph())
            for q in projection.store.quads_for_pattern(None, None, None, WORLD_GRAPH)
        )
        model.position = projection.position()
        return model

    def copy(self) -> WorldModel:
        """An independent model of the same world (cheap: the world graph is small, history is not in it)."""
        model = WorldModel()
        # Quads of the default graph go over as they are; the new model keeps no answer yet.
        model._store.extend(self._flush().quads_for_pattern(None, None, None, DefaultGraph()))
        model.position = self.position
        return model

    def facts(self) -> bytes:
        """The world's facts as they are now, as N-Triples (the vocabulary is not among them)."""
        return self._flush().dump(format=RdfFormat.N_TRIPLES, from_graph=DefaultGraph())

    @classmethod
    def from_facts(cls, ntriples: bytes, position: int) -> WorldModel:
        """The world model whose facts are `ntriples` (`facts` of a model), folded through `position`.

        Raises SyntaxError for text that is not N-Triples.
        """
        model = cls()
        model._store.load(ntriples, format=RdfFormat.N_TRIPLES, to_graph=DefaultGraph())
        model.position = position
        return model

    def apply(self, event: Event | None, position: int = 0) -> None:
        """Fold one event (non-world events change nothing)."""
        if event is None:
            return
        self._apply_delta(world_delta(event, position))
        self.position = max(self.position, position)

    def _apply_delta(self, delta: WorldDelta) -> None:
        reset, keys, add = delta.reset, delta.remove, delta.add
        if not (reset or keys or add):
            return
        self._values.clear()
        self._robots.clear()
        replaces = not reset and bool(keys)
        for t in add if replaces else ():
            if (t.subject, t.predicate) not in keys:
                replaces = False
                break
        # A reset drops every kept answer: the keys it touches need not be listed.
        touched = () if reset else keys if replaces else (*keys, *((t.subject, t.predicate) for t in add))
        if reset:
            self._reserving, self._reservations = None, None
        else:
            changed = [subject for subject, p in touched if p in _RESERVATION_KEYS]
            if changed:
                self._reservations = None
                self._reserving_stale.update(changed)
        kept = self._kinds_kept(delta) if not (reset or replaces) else frozenset()
        if self._minima and (reset or any(key[1] in _MINIMUM_KEYS and key not in kept for key in touched)):
            self._minima.clear()
        components = self._components
        if components.value is not None:
            # A component's location moved: the answer is mended at the next read, not asked again.
            mended = None if reset else components.mendable(touched, kept)
            if mended is None:
                components.value = None
                self.answers_dropped += 1
            else:
                components.stale.update(mended)
        locations = self._locations
        if locations.value is not None and (reset or locations.changed_by(touched, kept)):
            locations.value = None
            self.answers_dropped += 1
        if replaces:
            # It sets the values of `keys` whatever they were: a later replacement of the same keys
            # overrides it, one of other keys commutes with it, so it can wait for the next read.
            pending = self._pending
            for key in keys:
                pending[key] = []
            for t in delta.add:
                pending[(t.subject, t.predicate)].append(t)
            return
        if delta.reset:  # a new graph, not a cleared one: the cleared quads would stay in its chains
            self._pending = {}  # replaced with the rest
            self._store = self._rebuilt(Quad(t.subject, t.predicate, t.object) for t in delta.add)
            return
        store = self._flush()
        for subject, predicate in delta.remove:
            for quad in list(store.quads_for_pattern(subject, predicate, None, DefaultGraph())):
                store.remove(quad)
                self._removed += 1
        store.extend(Quad(t.subject, t.predicate, t.object) for t in delta.add)  # in the default graph
        self._rebuild_if_worn()

    def _kinds_kept(self, delta: WorldDelta) -> frozenset[tuple[NamedNode, NamedNode]]:
        """The type and subclass keys `delta` adds only triples to that the graph already holds (an
        inventory change restates the component's type): they leave every answer's members as they are."""
        if not any(t.predicate in _KINDS for t in delta.add):
            return frozenset()
        removed = set(delta.remove)
        store = self._flush()
        added: dict[tuple[NamedNode, NamedNode], bool] = {}
        for t in delta.add:
            if t.predicate in _KINDS:
                key = (t.subject, t.predicate)
                held = key not in removed and Quad(t.subject, t.predicate, t.object, DefaultGraph()) in store
                added[key] = added.get(key, True) and held
        return frozenset(key for key, held in added.items() if held)

    def _graph(self) -> Store:
        """The graph to read, every pending value replacement written."""
        self.reads += 1
        return self._flush()

    def _flush(self) -> Store:
        if self._pending:
            pending, self._pending = self._pending, {}
            store = self._store
            for (subject, predicate), triples in pending.items():
                wanted = [t.object for t in triples]
                for quad in list(store.quads_for_pattern(subject, predicate, None, DefaultGraph())):
                    if quad.object in wanted:  # a value replaced by itself (a docked robot's report) stays
                        wanted.remove(quad.object)
                        continue
                    store.remove(quad)
                    self._removed += 1
                store.extend(Quad(subject, predicate, value) for value in wanted)
            self._rebuild_if_worn()
        return self._store

    def _rebuild_if_worn(self) -> None:
        if self._removed >= _REBUILD_AFTER:
            self._store = self._rebuilt(self._store.quads_for_pattern(None, None, None, DefaultGraph()))

    def _rebuilt(self, default_graph: Iterable[Quad]) -> Store:
        """A new store holding the named graphs (the vocabulary) and `default_graph`, removed quads left behind."""
        store = Store()
        store.extend(
            q for q in self._store.quads_for_pattern(None, None, None) if not isinstance(q.graph_name, DefaultGraph)
        )
        store.extend(default_graph)
        self._removed = 0
        self.rebuilds += 1
        return store

    # -- questions ----------------------------------------------------------------

    def query(self, sparql: str, **bindings: NamedNode) -> list[dict[str, object]]:
        """Rows of a SELECT over the world (the namespaces of `namespaces.py` are predeclared);
        `bindings` substitute variables, e.g. `query("SELECT ?x WHERE { ?r ?p ?x }", r=node)`."""
        names, solutions = self._solutions(sparql, bindings)
        return [dict(zip(names, map(_python, row))) for row in solutions]  # a row iterates in variable order

    def _solutions(self, sparql: str, bindings: Mapping[str, NamedNode]) -> tuple[list[str], Any]:
        try:
            solutions = self._graph().query(
                sparql,
                prefixes=PREFIXES,
                use_default_graph_as_union=True,
                substitutions={Variable(k): v for k, v in bindings.items()},
            )
        except SyntaxError as exc:
            raise ConfigurationError(f"world query: {exc}") from None
        return [v.value for v in solutions.variables], solutions

    def locations(self) -> list[Location]:
        if self._locations.value is None:
            seen: dict[str, Location] = {}
            for row in self.query(_LOCATIONS):
                name = local_name(row["loc"])
                if name not in seen or row["kind"] != "location":
                    seen[name] = Location(name, str(row["kind"]), float(row["x"]), float(row["y"]))
            # Members are all things typed as locations: one without coordinates yet joins the
            # answer when it gets them.
            things = (local_name(row["loc"]) for row in self.query(_LOCATION_THINGS))
            self._locations.keep(tuple(sorted(seen.values(), key=lambda loc: loc.name)), things)
        return list(self._locations.value)

    def locations_answer(self) -> tuple[Location, ...]:
        """`locations()` as the kept answer itself: the same object until a location changes."""
        self.locations()
        answer = self._locations.value
        assert answer is not None
        return answer

    def coordinates(self, name: str) -> tuple[float, float]:
        """(x, y) of a location, or of a robot (its observed pose, else its location's)."""
        for loc in self.locations():
            if loc.name == name:
                return loc.x, loc.y
        robot = self._robot_or_none(name)
        if robot is not None:
            if robot.x is not None and robot.y is not None:
                return robot.x, robot.y
            if robot.location is not None:
                return self.coordinates(robot.location)
        raise ConfigurationError(f"world model has no location or robot named {name!r}")

    def distance(self, a: str, b: str) -> float:
        """Euclidean distance between two locations or robots (Eq. 1)."""
        (xa, ya), (xb, yb) = self.coordinates(a), self.coordinates(b)
        return fmath.hypot(xa - xb, ya - yb)

    def components(self, type: str | None = None, location: str | None = None) -> list[Component]:
        """Components by type and known location (None: any), ordered by name."""
        answer = self._components.value
        if answer is not None and self._components.stale:
            answer = self._mended_components(answer)
        if answer is None:
            rows = [tuple(row) for row in self._solutions(_COMPONENTS, {})[1]]  # ?c ?type ?loc ?expected
            answer = tuple(
                Component(
                    local_name(_python(c)),
                    local_name(_python(kind)),
                    local_name(_python(loc)) if loc is not None else None,
                    local_name(_python(expected)) if expected is not None else None,
                )
                for c, kind, loc, expected in rows
            )
            self._components.keep(answer, (c.name for c in answer))
            self._component_iris = _mendable_iris(answer, [row[0] for row in rows])
        return [
            item
            for item in answer
            if (type is None or item.type == type) and (location is None or item.location == location)
        ]

    def _mended_components(self, answer: tuple[Component, ...]) -> tuple[Component, ...] | None:
        """`answer` with the locations of its stale members read again; None when one of them cannot be
        mended in place (its name has several IRIs or rows, or it now has several locations), so the
        question is asked again. The same rows as the query, in its order (a member's types are
        unchanged)."""
        kept = self._components
        stale, kept.stale = kept.stale, set()
        graph = self._graph()
        fresh: dict[str, tuple[str | None, str | None]] = {}
        for subject in stale:
            name = _subject_name(subject)
            if self._component_iris.get(name) != subject:
                return None
            values = []
            for predicate in (HAS_LOCATION, EXPECTED_LOCATION):
                objects = [q.object for q in graph.quads_for_pattern(subject, predicate, None, DefaultGraph())]
                if len(objects) > 1:
                    return None
                values.append(local_name(_python(objects[0])) if objects else None)
            fresh[name] = (values[0], values[1])
        self.answers_mended += 1
        kept.value = tuple(Component(c.name, c.type, *fresh[c.name]) if c.name in fresh else c for c in answer)
        return kept.value

    def reservations(self) -> dict[str, tuple[str, ...]]:
        """The missions holding each reserved component (`ComponentsReserved`), by component, the earliest
        reservation in the log first. Two workers planning at the same instant can both reserve one
        component: it stays the first one's (`reserved_first_by_others`)."""
        return dict(self._held())

    def _held(self) -> Mapping[str, tuple[str, ...]]:
        if self._reservations is None:
            graph = self._graph()
            reserving = self._reserving
            if reserving is None:  # every reserving mission is read
                reserving = {}
                self._reserving_stale = {
                    q.subject for q in graph.quads_for_pattern(None, RESERVES, None, DefaultGraph())
                }
            # Only the missions whose reservations changed are read again (two index probes each).
            for m in self._reserving_stale:
                components = tuple(q.object for q in graph.quads_for_pattern(m, RESERVES, None, DefaultGraph()))
                ats = tuple(_python(q.object) for q in graph.quads_for_pattern(m, RESERVED_AT, None, DefaultGraph()))
                if components:
                    reserving[m] = (ats, components)
                else:
                    reserving.pop(m, None)
            self._reserving, self._reserving_stale = reserving, set()
            self._reservations = _holders(reserving)
        return self._reservations

    def reserved_first_by_others(self, mission_id: str) -> dict[str, str]:
        """Components `mission_id` holds that another mission reserved before it, with that mission: the
        other plan keeps them, this one has to do without."""
        return {
            c: holders[0] for c, holders in self._held().items() if mission_id in holders and holders[0] != mission_id
        }

    def reserved_by_others(self, mission_id: str) -> frozenset[str]:
        """Components another mission holds (and reserved first, when this one holds them too): out of this
        one's reach unless its own order names them."""
        return frozenset(c for c, holders in self._held().items() if holders[0] != mission_id)

    def believed_locations(self) -> Mapping[str, str | None]:
        """Where a plan should fetch each component (known, else expected), by name; kept as `components` is."""
        self.components()
        answer = self._components.value
        if self._believed[0] is not answer:
            assert answer is not None
            self._believed = (answer, MappingProxyType({c.name: c.believed_location for c in answer}))
        return self._believed[1]

    def component(self, name: str) -> Component:
        item = self.component_or_none(name)
        if item is None:
            raise ConfigurationError(f"world model has no component named {name!r}")
        return item

    def component_or_none(self, name: str) -> Component | None:
        """The component named `name`, None when the world has none of that name."""
        for item in self.components():
            if item.name == name:
                return item
        return None

    def carried_by(self, robot: str) -> tuple[str, ...]:
        """The components on `robot`, by name: the ones it reports carrying, and the ones whose location is
        the robot itself (a load the simulator recorded); what a mission that starts on it finds there."""
        located = (c.name for c in self.components() if c.location == robot)
        reported = self._robot_or_none(robot)
        return tuple(sorted({*located, *(reported.carrying if reported is not None else ())}))

    def robot_status(self, name: str) -> str | None:
        """The robot's agent status (CandidateForMission, NonCandidateForMission), None if unknown.

        Read straight from the graph: the valid-plan check asks every tick."""
        value = self._value(on(name), AGENT_STATUS)
        return None if value is None else local_name(value)

    def battery(self, name: str) -> float | None:
        """The robot's last reported battery fraction, None if never reported."""
        value = self._value(on(name), BATTERY)
        return None if value is None else float(value.value)

    def robot_xy(self, name: str) -> tuple[float, float] | None:
        """The robot's last reported (x, y), None if none was reported."""
        subject = on(name)
        x, y = self._value(subject, X), self._value(subject, Y)
        return None if x is None or y is None else (float(x.value), float(y.value))

    def _value(self, subject: NamedNode, predicate: NamedNode):
        key = (subject, predicate)
        pending = self._pending.get(key)
        if pending is not None:
            return pending[0].object if pending else None
        values = self._values
        if key in values:
            return values[key]
        value = None
        for quad in self._store.quads_for_pattern(subject, predicate, None, DefaultGraph()):
            value = quad.object
            break
        values[key] = value
        return value

    def count_by_location(self, component_type: str = "box") -> dict[str, int]:
        """Listing 1: how many components of the type each location holds, ordered by location."""
        rows = self.query(LISTING_1.format(component_type=_class_name(component_type)))
        return {local_name(r["location"]): int(r["count"]) for r in sorted(rows, key=lambda r: str(r["location"]))}

    def minima(self, location_class: str = "workstation") -> dict[str, int]:
        """Listing 2: the minimum number of components of each location of the class."""
        key = ("minima", location_class)
        answer = self._minima.get(key)
        if answer is None:
            rows = self.query(LISTING_2.format(location_class=_class_name(location_class)))
            answer = self._minima[key] = {
                local_name(r["component"]): int(r["usage"]) for r in sorted(rows, key=lambda r: str(r["component"]))
            }
        return dict(answer)

    def minimum(self, location: str, component_type: str = "box") -> int:
        """The minimum `location` keeps of `component_type` (0 when it keeps none)."""
        kind = next((loc.kind for loc in self.locations() if loc.name == location), None)
        if kind is None:
            raise ConfigurationError(f"world model has no location named {location!r}")
        key = ("types", location)
        applies = self._minima.get(key)
        if applies is None:
            rows = self.query("SELECT ?loc ?type WHERE { ?loc amr:minimumComponentType ?type }", loc=on(location))
            applies = self._minima[key] = {local_name(r["type"]) for r in rows}
        if applies and component_type not in applies:
            return 0
        return self.minima(kind).get(location, 0)

    def robot(self, name: str) -> RobotState:
        state = self._robot_or_none(name)
        if state is None:
            raise ConfigurationError(f"world model has no robot named {name!r}")
        return state

    def _robot_or_none(self, name: str) -> RobotState | None:
        try:
            return self._robots[name]
        except KeyError:
            state = self._robots[name] = self._read_robot(name)
            return state

    def _read_robot(self, name: str) -> RobotState | None:
        # An index probe per property, not a SPARQL query of OPTIONALs (several times the cost): a
        # mission reads its robot at every start and step. Each property's first value, as the query's first row.
        subject = on(name)
        graph = self._graph()
        if not any(True for _ in graph.quads_for_pattern(subject, None, None, DefaultGraph())):
            return None

        def first(predicate: NamedNode) -> Any:
            for quad in graph.quads_for_pattern(subject, predicate, None, DefaultGraph()):
                return _python(quad.object)
            return None

        x, y = first(X), first(Y)
        if x is None or y is None:  # one OPTIONAL binds both or neither
            x = y = None
        location, status, battery = first(HAS_LOCATION), first(AGENT_STATUS), first(BATTERY)
        carried = sorted(graph.quads_for_pattern(subject, CARRIES, None, DefaultGraph()), key=_object_order)
        return RobotState(
            name=name,
            location=local_name(location) if location is not None else None,
            docked=bool(first(DOCKED) or False),
            battery=float(battery) if battery is not None else None,
            carrying=tuple(local_name(_python(q.object)) for q in carried),
            status=local_name(status) if status is not None else None,
            x=float(x) if x is not None else None,
            y=float(y) if y is not None else None,
        )

    def triples(self) -> set[tuple[str, str, str]]:
        """Every triple as N-Triples term strings (for comparisons in tests and audits)."""
        return {
            (str(q.subject), str(q.predicate), str(q.object))
            for q in self._graph().quads_for_pattern(None, None, None, DefaultGraph())
        }


def _holders(
    reserving: Mapping[object, tuple[tuple[object, ...], tuple[object, ...]]],
) -> Mapping[str, tuple[str, ...]]:
    """The missions holding each component, as SPARQL's `?m amr:reserves ?c OPTIONAL { ?m amr:reservedAt ?at }
    ORDER BY ?c ?at ?m` orders its rows (IRIs by their text, an unbound reservedAt first, then numbers by
    value), one entry per row."""
    rows = []
    for m, (ats, components) in reserving.items():
        mission = unquote(str(_python(m)).removeprefix(_MISSION_IRI))
        for c in components:
            for at in ats or (None,):
                rank = (0, 0) if at is None else (1, at) if isinstance(at, int | float) else (2, str(at))
                rows.append((_term_text(c), rank, _term_text(m), local_name(_python(c)), mission))
    rows.sort(key=lambda row: row[:3])
    held: dict[str, list[str]] = {}
    for *_, component, mission in rows:
        held.setdefault(component, []).append(mission)
    return MappingProxyType({c: tuple(ms) for c, ms in held.items()})


def _object_order(quad: Quad) -> tuple[int, str]:
    # ORDER BY of the objects: IRIs before literals, each by its text.
    return (0 if isinstance(quad.object, NamedNode) else 1, _term_text(quad.object))


def _term_text(term: object) -> str:
    return term.value if isinstance(term, NamedNode | Literal) else str(term)


def _mendable_iris(answer: Sequence[Component], iris: Sequence[object]) -> Mapping[str, NamedNode]:
    """The IRI of each component of `answer` (its rows, with the IRI of each) that has one IRI and one
    row per type: the members whose rows can be mended in place."""
    by_name: dict[str, set[object]] = {}
    rows: set[tuple[str, str]] = set()
    repeated: set[str] = set()
    for component, iri in zip(answer, iris, strict=True):
        by_name.setdefault(component.name, set()).add(iri)
        if (component.name, component.type) in rows:
            repeated.add(component.name)
        rows.add((component.name, component.type))
    return {
        name: iri
        for name, found in by_name.items()
        if len(found) == 1 and name not in repeated and isinstance(iri := next(iter(found)), NamedNode)
    }


def lab_world_path() -> Path:
    return data_path("domains", "lab", "world.ttl")


def lab_world_event() -> WorldLoaded:
    """The WorldLoaded event that puts the shipped lab world into a log."""
    import hashlib

    text = lab_world_path().read_text(encoding="utf-8")
    return WorldLoaded(name="lab", turtle=text, digest=hashlib.sha256(text.encode()).hexdigest())


def _class_name(name: str) -> str:
    """A class local name safe to format into the paper's listings."""
    if not _LOCAL_NAME.fullmatch(name):
        raise ConfigurationError(f"{name!r} is not a class name of the world (letters, digits, _ and -)")
    return name


_LOCAL_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_\-]*")


def _python(term: object) -> object:
    if term is None:
        return None
    if isinstance(term, Literal):
        datatype = term.datatype.value
        convert = _LITERAL_VALUES.get(datatype)
        if convert is None:
            convert = _LITERAL_VALUES[datatype] = _literal_value(datatype)
        return convert(term.value)
    return _subject_name(term)


#: How a literal's text becomes a Python value, by datatype IRI (filled as datatypes are met).
_LITERAL_VALUES: dict[str, Callable[[str], object]] = {}


def _literal_value(datatype: str) -> Callable[[str], object]:
    name = datatype.rsplit("#", 1)[-1]
    if name in ("integer", "int", "long", "nonNegativeInteger"):
        return int
    if name in ("decimal", "double", "float"):
        return float
    if name == "boolean":
        return "true".__eq__
    return str
