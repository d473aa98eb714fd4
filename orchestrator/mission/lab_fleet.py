"""The lab of Fig. 11 with a fleet: idmind and more robots docked at the dock, for fleet-scale runs.

`fleet_world` is the shipped world (`domains/lab/world.ttl`) with the extra robots;
`write_fleet_scenario` writes the lab scenario with every robot (a daemon's mission
simulates its own robot only, so robots do not meet). Used by the several-workers
tests and the sustained-run benchmark; `load_fleet_world` puts the world into an
empty log in place of the lab's own.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from orchestrator.events import WorldLoaded
from orchestrator.knowledge.bootstrap import LOAD_COMMAND_ID, WORLD_STREAM
from orchestrator.knowledge.world import lab_world_path
from orchestrator.resources import data_path
from orchestrator.store import NO_STREAM, EventStore


def fleet_names(count: int) -> list[str]:
    """idmind (the lab's robot) and `count - 1` more: amr_02, amr_03, ..."""
    return ["idmind", *(f"amr_{i:02d}" for i in range(2, count + 1))]


def fleet_world(robots: list[str]) -> WorldLoaded:
    """The lab world with every robot of `robots` but idmind added, docked at the dock."""
    extra = "".join(
        f'\non:{r} a cora:Robot ; rdfs:label "{r}" ; on:hasLocation on:dock ; amr:docked true ;\n'
        f'    amr:batteryLevel "1.0"^^xsd:decimal ; amr:hasAgentStatus amr:CandidateForMission .\n'
        f"on:lab_fleet dul:hasMember on:{r} .\n"
        for r in robots
        if r != "idmind"
    )
    text = lab_world_path().read_text(encoding="utf-8") + "\n# -- the fleet --" + extra
    return WorldLoaded(name=f"lab{len(robots)}", turtle=text, digest=hashlib.sha256(text.encode()).hexdigest())


def write_fleet_scenario(directory: Path, robots: list[str]) -> Path:
    """The lab scenario with `robots`, all at the dock, as a file in `directory` (a `fleet.source` path)."""
    path = directory / f"lab{len(robots)}.yaml"
    listed = "".join(f"  - {{name: {r}, start: dock}}\n" for r in robots)
    path.write_text(
        f"name: lab{len(robots)}\nbase: {data_path('domains', 'lab', 'scenario.yaml')}\n"
        f"robots:\n{listed}scripts: {{}}\n"
    )
    return path


def load_fleet_world(store: EventStore, robots: list[str]) -> None:
    """Load the fleet's world into a log whose world stream is empty (before anything loads the lab's)."""
    store.append(WORLD_STREAM, [fleet_world(robots)], NO_STREAM, LOAD_COMMAND_ID, sim_time=0.0)


__all__ = ["fleet_names", "fleet_world", "load_fleet_world", "write_fleet_scenario"]
