"""The lab of Fig. 11 with a fleet: idmind and more robots, each docked at a dock of its own, in one world.

The robots share the lab (they meet, yield and can block each other), so each
extra robot gets its own docking station along the west wall (`dock_2`, `dock_3`,
... 1.5 m apart, where the map leaves room) and goes back to it. `fleet_world` is
the shipped world (`domains/lab/world.ttl`) with those docks and robots;
`write_fleet_scenario` writes the lab scenario with them; `load_fleet_world` puts
the world into an empty log in place of the lab's own. Used by the several-workers
tests and the fleet benchmarks.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from orchestrator.events import WorldLoaded
from orchestrator.knowledge.bootstrap import LOAD_COMMAND_ID, WORLD_STREAM
from orchestrator.knowledge.world import lab_world_path
from orchestrator.resources import data_path
from orchestrator.store import NO_STREAM, EventStore

#: y of the extra docks along x = 0 (the lab's dock is at the origin), nearest first.
_DOCK_Y = (-1.5, 1.5, -3.0, 3.0, -4.5, 4.5, -6.0, 6.0, -7.5, 7.5)


def fleet_names(count: int) -> list[str]:
    """idmind (the lab's robot) and `count - 1` more: amr_02, amr_03, ..."""
    if not 1 <= count <= len(_DOCK_Y) + 1:
        raise ValueError(f"the lab has docks for 1..{len(_DOCK_Y) + 1} robots, not {count}")
    return ["idmind", *(f"amr_{i:02d}" for i in range(2, count + 1))]


def fleet_docks(robots: list[str]) -> dict[str, tuple[str, float, float]]:
    """robot -> (its dock, x, y): idmind at the lab's dock, each other robot at a dock of its own."""
    docks = {"idmind": ("dock", 0.0, 0.0)}
    for k, robot in enumerate(r for r in robots if r != "idmind"):
        docks[robot] = (f"dock_{k + 2}", 0.0, _DOCK_Y[k])
    return {r: docks[r] for r in robots}


def fleet_world(robots: list[str]) -> WorldLoaded:
    """The lab world with every robot of `robots` but idmind added, each docked at its own dock."""
    extra = []
    for robot, (dock, x, y) in fleet_docks(robots).items():
        if robot == "idmind":
            continue
        extra.append(
            f'\non:{dock} a on:docking_station ; rdfs:label "{dock}" ;\n'
            f'    amr:xCoordinate "{x}"^^xsd:decimal ; amr:yCoordinate "{y}"^^xsd:decimal .\n'
            f'on:{robot} a cora:Robot ; rdfs:label "{robot}" ; on:hasLocation on:{dock} ; amr:docked true ;\n'
            f'    amr:batteryLevel "1.0"^^xsd:decimal ; amr:hasAgentStatus amr:CandidateForMission .\n'
            f"on:lab_fleet dul:hasMember on:{robot} .\n"
        )
    text = lab_world_path().read_text(encoding="utf-8") + "\n# -- the fleet --" + "".join(extra)
    return WorldLoaded(name=f"lab{len(robots)}", turtle=text, digest=hashlib.sha256(text.encode()).hexdigest())


def write_fleet_scenario(directory: Path, robots: list[str]) -> Path:
    """The lab scenario with `robots`, each at its own dock, as a file in `directory` (a `fleet.source` path)."""
    from sim.scenario import load_scenario

    base = data_path("domains", "lab", "scenario.yaml")
    lab = load_scenario(str(base))
    locations = {name: (loc.kind, loc.pose.x, loc.pose.y, loc.pose.theta) for name, loc in lab.locations.items()}
    for dock, x, y in (d for r, d in fleet_docks(robots).items() if r != "idmind"):
        locations[dock] = ("dock", x, y, 3.1416)
    listed_locations = "".join(
        f"  {name}: {{kind: {kind}, pose: [{x}, {y}, {theta}]}}\n" for name, (kind, x, y, theta) in locations.items()
    )
    listed_robots = "".join(f"  - {{name: {r}, start: {dock}}}\n" for r, (dock, _, _) in fleet_docks(robots).items())
    path = directory / f"lab{len(robots)}.yaml"
    path.write_text(
        f"name: lab{len(robots)}\nbase: {base}\nlocations:\n{listed_locations}robots:\n{listed_robots}scripts: {{}}\n"
    )
    return path


def load_fleet_world(store: EventStore, robots: list[str]) -> None:
    """Load the fleet's world into a log whose world stream is empty (before anything loads the lab's)."""
    store.append(WORLD_STREAM, [fleet_world(robots)], NO_STREAM, LOAD_COMMAND_ID, sim_time=0.0)


__all__ = ["fleet_docks", "fleet_names", "fleet_world", "load_fleet_world", "write_fleet_scenario"]
