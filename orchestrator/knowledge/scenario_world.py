"""The world model of a simulated fleet: its own `world.ttl`, or one made from its scenario.

A scenario folder may hold a hand-written `world.ttl` (the lab's has Table 3's minima,
box_1's expected shelf and the Fig. 14 fields); `world_for_scenario` uses it when it is
there. Otherwise the world is written from the scenario itself: every dock, warehouse
and workstation as an individual of its class at its pose, every robot docked at its
start with a full battery and a candidate for missions, every component where the
scenario's inventory puts it (one its `catalogue` names but no inventory holds: known, at no
location), the operators as the fleet's human group. Waypoints are
left out (the planner drives between places where work is done). Deterministic: the
same scenario gives the same text, so the same WorldLoaded digest.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from orchestrator.events import WorldLoaded
from orchestrator.knowledge.bootstrap import world_event
from sim.scenario import load_scenario, resolve_scenario
from sim.specs import Scenario

#: Scenario location kinds and the world vocabulary's classes for them.
LOCATION_CLASSES = {"dock": "docking_station", "warehouse": "warehouse", "workstation": "workstation"}

_PREFIXES = """@prefix on:   <http://www.semanticweb.org/idmind#> .
@prefix amr:  <https://w3id.org/amrorch/ontology#> .
@prefix cora: <http://purl.org/ieee1872-owl/cora-bare#> .
@prefix dul:  <http://www.ontologydesignpatterns.org/ont/dul/DUL.owl#> .
@prefix owl:  <http://www.w3.org/2002/07/owl#> .
@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .
@prefix xsd:  <http://www.w3.org/2001/XMLSchema#> .
"""


def world_for_scenario(source: str) -> WorldLoaded:
    """The WorldLoaded of the scenario `source` (a shipped name or a path): `world.ttl` beside its file, else
    the world written from the scenario. Raises ConfigurationError naming the file that is wrong."""
    path = resolve_scenario(source)
    beside = path.parent / "world.ttl"
    if beside.is_file():
        return world_event(beside, path.parent.name)  # the folder's world: "lab" for every lab scenario
    scenario = load_scenario(source)
    text = scenario_turtle(scenario)
    return WorldLoaded(name=scenario.name, turtle=text, digest=hashlib.sha256(text.encode("utf-8")).hexdigest())


def scenario_turtle(scenario: Scenario) -> str:
    """The world model of `scenario` as Turtle (see module docstring)."""
    out = [f"# The world of scenario {scenario.name!r} ({_display(scenario.file)}), written from the scenario.", ""]
    out.append(_PREFIXES)
    out.append("# -- locations --")
    for name, loc in scenario.locations.items():
        cls = LOCATION_CLASSES.get(loc.kind)
        if cls is None:
            continue
        out.append(
            f'on:{name} a on:{cls} ; rdfs:label "{name}" ;\n'
            f'    amr:xCoordinate "{_decimal(loc.pose.x)}"^^xsd:decimal ; '
            f'amr:yCoordinate "{_decimal(loc.pose.y)}"^^xsd:decimal .'
        )
    out += ["", "# -- robots --"]
    fleet = f"{scenario.name}_fleet"
    for robot in scenario.robots:
        out.append(
            f'on:{robot.name} a cora:Robot ; rdfs:label "{robot.name}" ; on:hasLocation on:{robot.start} ;\n'
            f"    amr:docked {'true' if scenario.locations[robot.start].kind == 'dock' else 'false'} ; "
            'amr:batteryLevel "1.0"^^xsd:decimal ; amr:hasAgentStatus amr:CandidateForMission .'
        )
    members = ", ".join(f"on:{r.name}" for r in scenario.robots)
    out.append(f'on:{fleet} a cora:RobotGroup ; rdfs:label "{scenario.name} fleet" ; dul:hasMember {members} .')
    if scenario.operators:
        people = ", ".join(f"on:{op.name}" for op in scenario.operators)
        out.append(f"on:{fleet} amr:interactsWith on:{scenario.name}_operators .")
        out.append(
            f'on:{scenario.name}_operators a amr:HumanGroup ; rdfs:label "{scenario.name} operators" ; '
            f"dul:hasMember {people} ."
        )
        out += [f'on:{op.name} a amr:HumanAgent ; rdfs:label "{op.name}" .' for op in scenario.operators]
    out += ["", "# -- components --"]
    present = {item.id for item in scenario.items}
    kinds = {item.type for item in scenario.items} | set(scenario.catalogue.values())
    for kind in sorted(kinds - {"box", "cylinder"}):
        out.append(f"on:{kind} a owl:Class ; rdfs:subClassOf on:component .")
    for item in scenario.items:
        out.append(f'on:{item.id} a on:{item.type} ; rdfs:label "{item.id}" ; on:hasLocation on:{item.location} .')
    # Catalogued but in no inventory: known, and nowhere (a goal may name it; recovery finds an equivalent).
    for name, kind in sorted(scenario.catalogue.items()):
        if name not in present:
            out.append(f'on:{name} a on:{kind} ; rdfs:label "{name}" .')
    return "\n".join(out) + "\n"


def _decimal(value: float) -> str:
    return repr(float(value))


def _display(path: Path) -> str:
    return path.name if path.is_absolute() else str(path)


__all__ = ["LOCATION_CLASSES", "scenario_turtle", "world_for_scenario"]
