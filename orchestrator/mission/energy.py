"""What the rest of a plan costs the robot: distance, time and battery, from the simulator's energy model.

`plan_demand` walks the plan's unfinished steps from where the robot is: a move is its
straight line times a detour factor, a dock the way to the nearest docking station,
loading and unloading the operator's usual time. The battery the walk needs is the
simulator's model (`sim.robot.RobotParams`: drain per metre driven, per second awake;
charge per second docked). It is an estimate meant to err high; it decides nothing itself:
the valid-plan check (`plan_nodes`), the recharge strategy and the schedule context use it.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from orchestrator import fmath
from orchestrator.knowledge.world import WorldModel

DOCKING_STATION = "docking_station"


@dataclass(frozen=True, slots=True)
class EnergyModel:
    """The simulator's battery model and the pace the estimate assumes (defaults: `sim.robot.RobotParams`)."""

    drain_per_m: float = 0.0005
    drain_per_s: float = 0.00005
    charge_per_s: float = 0.0005
    #: Average speed along a path, m/s (the robot's top speed is 1 m/s; turns and starts cost).
    cruise_speed: float = 0.6
    #: Path length over straight-line distance (walls, corridors).
    detour: float = 1.4
    #: Seconds an operator takes to load or unload.
    handling_time: float = 60.0
    #: Seconds to undock or to dock once at the station.
    docking_time: float = 10.0


DEFAULT_ENERGY = EnergyModel()


@dataclass(frozen=True, slots=True)
class PlanDemand:
    """What the steps need: metres driven, seconds taken, battery fraction used."""

    distance: float
    seconds: float
    energy: float


def plan_demand(
    steps: Iterable[tuple[str, ...]],
    world: WorldModel,
    start: tuple[float, float],
    model: EnergyModel = DEFAULT_ENERGY,
) -> PlanDemand:
    """Distance, time and energy of `steps` (plan actions in order) for a robot now at `start`."""
    x, y = start
    metres = seconds = 0.0
    for action in steps:
        name = action[0]
        if name == "move_base":
            tx, ty = world.coordinates(action[2])
        elif name == "dock":
            tx, ty = _nearest_dock(world, (x, y))
            seconds += model.docking_time
        else:
            if name in ("wait_until_loading", "wait_until_unload"):
                seconds += model.handling_time
            elif name == "undock":
                seconds += model.docking_time
            continue
        leg = fmath.hypot(tx - x, ty - y) * model.detour
        metres += leg
        seconds += leg / model.cruise_speed
        x, y = tx, ty
    return PlanDemand(metres, seconds, metres * model.drain_per_m + seconds * model.drain_per_s)


def charging_time(level: float, needed: float, model: EnergyModel = DEFAULT_ENERGY) -> float:
    """Sim seconds docked to charge from `level` to `needed` (0 when already there)."""
    if level >= needed or model.charge_per_s <= 0:
        return 0.0
    return (min(needed, 1.0) - level) / model.charge_per_s


def _nearest_dock(world: WorldModel, xy: tuple[float, float]) -> tuple[float, float]:
    docks = [loc for loc in world.locations() if loc.kind == DOCKING_STATION]
    if not docks:
        return xy
    nearest = min(docks, key=lambda loc: (fmath.hypot(loc.x - xy[0], loc.y - xy[1]), loc.name))
    return nearest.x, nearest.y
