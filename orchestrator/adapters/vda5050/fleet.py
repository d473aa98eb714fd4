"""`fleet.source = "vda5050:mqtt://HOST:PORT"`: which broker, which robots (by manufacturer and serial number),
and the map whose locations are the orders' nodes. Configuration only: no I/O beyond reading the scenario.
"""

from __future__ import annotations

from dataclasses import dataclass

from orchestrator.adapters.vda5050.mqtt import BrokerUrl
from orchestrator.adapters.vda5050.wire import INTERFACE, Vehicle
from orchestrator.errors import ConfigurationError


@dataclass(frozen=True, slots=True)
class VdaFleet:
    """`fleet.source = "vda5050:mqtt://HOST:PORT"`: the broker, the robots by name, the map's locations."""

    broker: BrokerUrl
    robots: dict[str, Vehicle]
    #: Location name -> (x, y, theta) on the map `map_id` (the scenario the world model is loaded from).
    locations: dict[str, tuple[float, float, float]]
    scenario: str
    map_id: str = "map"
    interface: str = INTERFACE

    @classmethod
    def parse_robots(cls, text: str, where: str = "fleet.robots") -> dict[str, Vehicle]:
        """`name=manufacturer/serialNumber, ...` -> {name: Vehicle}; ConfigurationError names `where`."""
        robots: dict[str, Vehicle] = {}
        for part in (p.strip() for p in text.split(",")):
            if not part:
                continue
            name, _, ident = part.partition("=")
            manufacturer, _, serial = ident.strip().partition("/")
            if not (name.strip() and manufacturer and serial) or "/" in serial or "+" in ident or "#" in ident:
                raise ConfigurationError(f"{where}: {part!r} is not name=manufacturer/serialNumber")
            if name.strip() in robots:
                raise ConfigurationError(f"{where}: robot {name.strip()!r} is listed twice")
            robots[name.strip()] = Vehicle(manufacturer, serial)
        if not robots:
            raise ConfigurationError(f"{where}: list the fleet's robots as name=manufacturer/serialNumber, ...")
        return robots


def vda_fleet(source: str, scenario: str, robots: str) -> VdaFleet:
    """The VdaFleet of `fleet.source = "vda5050:mqtt://HOST:PORT"`, the map of `scenario`, `fleet.robots`."""
    from sim.scenario import load_scenario

    if not source.startswith("vda5050:"):
        raise ConfigurationError(f"fleet.source {source!r}: a VDA 5050 fleet is vda5050:mqtt://HOST:PORT")
    broker = BrokerUrl.parse(source.removeprefix("vda5050:"), "fleet.source")
    spec = load_scenario(scenario)
    locations = {name: (loc.pose.x, loc.pose.y, _wrap(loc.pose.theta)) for name, loc in sorted(spec.locations.items())}
    return VdaFleet(broker, VdaFleet.parse_robots(robots), locations, scenario)


def _wrap(theta: float) -> float:
    """An angle in [-pi, pi] (VDA 5050 node positions)."""
    while theta > 3.14159265359:
        theta -= 2 * 3.141592653589793
    while theta < -3.14159265359:
        theta += 2 * 3.141592653589793
    return theta


__all__ = ["VdaFleet", "vda_fleet"]
