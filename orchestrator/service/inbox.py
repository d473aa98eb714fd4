"""The operator's inbox: a help request with what the robot needs, as the screen of Fig. 14 shows it.

A request names only its reason and options; the component, its code, location, shelf,
parts per box and the quantity come from the order its failed task served and from the
world model's facts about that component (`amr:shelfPosition`, `amr:partsPerBox`, where it
is expected). Pure functions over the board's request dicts; no log, no HTTP.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from orchestrator.knowledge.world import WorldModel

_FACTS = """
SELECT ?c ?type ?label ?loc ?expected ?shelf ?parts WHERE {
  ?c a ?type . ?type rdfs:subClassOf* on:component . FILTER(?type != on:component)
  OPTIONAL { ?c rdfs:label ?label }
  OPTIONAL { ?c on:hasLocation ?loc }
  OPTIONAL { ?c amr:expectedLocation ?expected }
  OPTIONAL { ?c amr:shelfPosition ?shelf }
  OPTIONAL { ?c amr:partsPerBox ?parts }
} ORDER BY ?c ?type"""


@dataclass(frozen=True, slots=True)
class ComponentFacts:
    """What the world model says of one component for the operator's screen."""

    code: str
    type: str
    label: str
    location: str | None
    shelf: int | None
    parts_per_box: int | None


def component_facts(world: WorldModel) -> dict[str, ComponentFacts]:
    """Every component of the world model by its code (the local name of its IRI)."""
    out: dict[str, ComponentFacts] = {}
    for row in world.query(_FACTS):
        code = str(row["c"])
        if code in out:
            continue  # a component typed twice (box and a superclass): the first, by name order
        where = row["loc"] if row["loc"] is not None else row["expected"]
        out[code] = ComponentFacts(
            code,
            str(row["type"]),
            str(row["label"]) if row["label"] is not None else code,
            None if where is None else str(where),
            None if row["shelf"] is None else int(row["shelf"]),
            None if row["parts"] is None else int(row["parts"]),
        )
    return out


def request_card(
    request: Mapping[str, Any], facts: Mapping[str, ComponentFacts], locations: Iterable[str]
) -> dict[str, Any]:
    """`request` (a board item) with the Fig. 14 fields, the robot's message and the destinations it may take."""
    order = request.get("order") or {}
    task = list(request.get("task") or ())
    known = sorted(set(locations))
    code = order.get("component") or next((a for a in task[1:] if a in facts), None)
    fact = facts.get(code) if code else None
    location = None
    if code and code in task[1:]:  # a load or unload names where it happens
        location = next((a for a in task[1:] if a in known), None)
    if location is None and fact is not None:
        location = fact.location
    destination = order.get("destination")
    robot = request.get("robot") or "the robot"
    doing = f" while doing {' '.join(task)}" if task else ""
    return {
        **request,
        "component": None if fact is None else fact.label,
        "component_type": order.get("component_type") or (None if fact is None else fact.type),
        "code": code,
        "location": location,
        "shelf": None if fact is None else fact.shelf,
        "parts_per_box": None if fact is None else fact.parts_per_box,
        "quantity": order.get("quantity"),
        "destination": destination,
        "message": f"{robot} needs help{doing}: {request.get('reason', '')}",
        "destinations": [name for name in known if name != destination],
    }


__all__ = ["ComponentFacts", "component_facts", "request_card"]
