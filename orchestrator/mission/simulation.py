"""The simulated fleet a daemon drives: each mission in a fresh simulation started where the log left the lab.

A mission's simulation is the shipped scenario with the mission's robot only
(robots do not meet: each mission has a simulation of its own) and it and the
components moved to where the log's world model has them at `world_position` (robots at
their location, docked or not; components at their known or carrying holder;
one the world only expects somewhere stays where the scenario has it), seeded from the fleet's seed and the mission id. Its `SimulationStarted`
event records exactly that, so the log alone re-creates the simulation: a worker
taking a mission over re-runs it from there (`orchestrator.replay.resume`), and
replay and what-if start from the same state. The state is the log's, not the
previous simulation's: what the simulator never reported (a person's walk, an
operator's timer) starts afresh, and a robot caught between locations starts
facing +x at its last observed position.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass, replace

from orchestrator.events import SimulationStarted
from orchestrator.fmath import numeric_stack
from orchestrator.knowledge.world import WorldModel
from sim.adapter import SimAdapter
from sim.scenario import load_scenario
from sim.shapes import Pose
from sim.specs import ItemSpec, Scenario


def mission_seed(fleet_seed: int, mission_id: str) -> int:
    """A mission's simulation seed: stable across runs and hosts (no hash randomisation)."""
    return zlib.crc32(f"{fleet_seed}:{mission_id}".encode())


def scenario_at(scenario: Scenario, world: WorldModel, robot: str) -> Scenario:
    """`scenario` with only `robot`, and it and the components where `world` has them (see module docstring)."""
    if robot not in {spec.name for spec in scenario.robots}:
        known = ", ".join(spec.name for spec in scenario.robots)
        raise ValueError(f"scenario {scenario.name!r} has no robot {robot!r} (it has: {known})")
    robots = []
    for spec in (s for s in scenario.robots if s.name == robot):
        state = world._robot_or_none(spec.name)
        if state is None:
            robots.append(spec)
        elif state.location in scenario.locations:
            robots.append(
                replace(spec, start=state.location, pose=scenario.locations[state.location].pose, docked=state.docked)
            )
        elif state.x is not None and state.y is not None:
            robots.append(replace(spec, start="", pose=Pose(state.x, state.y, 0.0), docked=False))
        else:
            robots.append(spec)
    carried = {c: r.name for r in robots if (state := world._robot_or_none(r.name)) for c in state.carrying}
    holders = {robot} | set(scenario.locations)
    # What another robot carries stays with it, out of this simulation.
    items: dict[str, ItemSpec] = {i.id: i for i in scenario.items if i.location in holders}
    for component in world.components():
        # Only what the log knows: an expected location is a belief the simulation may prove wrong.
        holder = carried.get(component.name) or component.location
        if holder in holders:
            items[component.name] = ItemSpec(component.name, component.type, holder)
    return replace(scenario, robots=tuple(robots), items=tuple(items.values()))


@dataclass(frozen=True)
class SimulatedFleet:
    """`fleet.source = sim:<scenario>`: what starts each mission's simulation (see module docstring)."""

    scenario: str
    seed: int
    max_sim_time: float = 1800.0

    def begin(self, mission_id: str, world_position: int) -> SimulationStarted:
        """The event that records the simulation a mission starts now, from the world at `world_position`."""
        return SimulationStarted(
            mission_id,
            self.scenario,
            mission_seed(self.seed, mission_id),
            self.max_sim_time,
            world_position,
            numeric_stack(),
        )


def start_simulation(started: SimulationStarted, world: WorldModel | None = None, robot: str = "") -> SimAdapter:
    """The simulation `started` records for the mission of `robot`; `world` is the log's world at its
    `world_position` (if it has one)."""
    scenario = load_scenario(started.scenario)
    if started.world_position is not None:
        if world is None:
            raise ValueError(
                f"mission {started.mission_id}: its simulation starts from the world at position "
                f"{started.world_position}; pass that world"
            )
        scenario = scenario_at(scenario, world, robot)
    return SimAdapter.from_scenario(scenario, seed=started.seed)


__all__ = ["SimulatedFleet", "mission_seed", "scenario_at", "start_simulation"]
