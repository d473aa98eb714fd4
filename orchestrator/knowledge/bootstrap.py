"""Put the shipped lab world into a fresh database's `world` stream, once, after checking the file.

`amrorch db upgrade`, the first `amrorch sparql` and a mission on an empty log call
`ensure_world_loaded`, so Listings 1 and 2 answer out of the box. The world file is
parsed and checked before anything is appended: a broken file is an error naming the
file and line, and nothing is written (a retry after the fix appends it once). It never
replaces a world already in the log: an existing `world` stream is left as it is.
"""

from __future__ import annotations

import hashlib
import re
from pathlib import Path

import rdflib

from orchestrator.errors import ConcurrencyError, ConfigurationError
from orchestrator.events import WorldLoaded
from orchestrator.knowledge.source_lines import StatementIndex
from orchestrator.knowledge.terms import amr, local_name, on
from orchestrator.knowledge.world import WorldModel, lab_world_event, lab_world_path
from orchestrator.store import NO_STREAM, EventStore

WORLD_STREAM = "world"
LOAD_COMMAND_ID = "world-load-lab"
#: Properties whose values the planner and recovery read as numbers.
_NUMBERS = (amr("xCoordinate"), amr("yCoordinate"), amr("batteryLevel"), on("MinimumNumberComponets"))
_AT_LINE = re.compile(r"at line (\d+)")


def world_event(path: Path, name: str) -> WorldLoaded:
    """The WorldLoaded event of the world file at `path`, once it parses and holds a usable world.

    Raises ConfigurationError naming the file and, where the parser or a statement gives one, the line.
    """
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigurationError(f"{path}: cannot read the world file: {exc}") from None
    try:
        model = WorldModel.from_turtle(text, str(path))
    except ConfigurationError as exc:
        line = _AT_LINE.search(str(exc))
        if line is None:
            raise
        raise ConfigurationError(f"{path}:{line.group(1)}: {str(exc).removeprefix(f'{path}: ')}") from None
    check_world(model, path)
    return WorldLoaded(name=name, turtle=text, digest=hashlib.sha256(text.encode()).hexdigest())


def check_world(model: WorldModel, path: Path) -> None:
    """Raise ConfigurationError (file:line) unless the world has locations and robots and its numbers are numbers."""
    for predicate in _NUMBERS:
        for row in model.query(f"SELECT (STR(?s) AS ?iri) (STR(?v) AS ?text) WHERE {{ ?s {predicate} ?v }}"):
            iri, text = str(row["iri"]), str(row["text"])
            if not _is_number(text):
                where = StatementIndex([path]).first(rdflib.URIRef(iri), rdflib.URIRef(predicate.value)) or str(path)
                raise ConfigurationError(f"{where}: {local_name(iri)} {local_name(predicate)} {text!r} is not a number")
    if not model.locations():
        raise ConfigurationError(
            f"{path}: the world has no locations (individuals of a subclass of on:location with "
            "amr:xCoordinate and amr:yCoordinate)"
        )
    if not model.query("SELECT ?r WHERE { ?r a cora:Robot }"):
        raise ConfigurationError(f"{path}: the world has no robot (an individual of cora:Robot)")


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def ensure_world_loaded(store: EventStore, path: Path | None = None, *, world: WorldLoaded | None = None) -> int | None:
    """Append WorldLoaded to an empty `world` stream; its position, or None if it had events.

    `world` is the event to load (a fleet's, `knowledge.scenario_world.world_for_scenario`), else
    the file at `path` (default: the shipped lab world) is checked first (`world_event`): a broken one raises
    ConfigurationError and nothing is appended. Idempotent: the command id makes a repeated or
    concurrent call write nothing.
    """
    if store.stream_version(WORLD_STREAM) != NO_STREAM:
        return None
    event = world if world is not None else world_event(path or lab_world_path(), "lab")
    try:
        positions = store.append(WORLD_STREAM, [event], NO_STREAM, LOAD_COMMAND_ID, correlation_id=None, sim_time=0.0)
    except ConcurrencyError:
        return None
    return positions[0]


__all__ = [
    "LOAD_COMMAND_ID",
    "WORLD_STREAM",
    "check_world",
    "ensure_world_loaded",
    "lab_world_event",
    "world_event",
]
