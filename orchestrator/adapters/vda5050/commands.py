"""`amrorch sim agv`: a scenario's robots as VDA 5050 vehicles on an MQTT broker, until stopped."""

from __future__ import annotations

import threading
from typing import Annotated

import typer

from orchestrator.errors import ConfigurationError
from orchestrator.service.stop_signals import stop_on_signals


def agv_command(
    scenario: Annotated[str, typer.Option("--scenario", help="A shipped scenario or a path.")] = "lab",
    broker: Annotated[
        str, typer.Option("--broker", help="The MQTT broker, mqtt://HOST:PORT.")
    ] = "mqtt://127.0.0.1:1883",
    seed: Annotated[int, typer.Option("--seed", help="Seed of every random source of the simulation.")] = 1,
    pace: Annotated[float, typer.Option("--pace", help="Sim seconds per wall second.")] = 1.0,
    state_every: Annotated[float, typer.Option("--state-every", help="Wall seconds between periodic states.")] = 1.0,
    until: Annotated[
        float | None, typer.Option("--until", help="Stop at this sim time (default: run until signalled).")
    ] = None,
) -> None:
    """Run SCENARIO's robots as VDA 5050 2.1 vehicles (manufacturer `amrorch`, serial number the robot's name)."""
    from orchestrator.adapters.vda5050.mqtt import BrokerUrl
    from orchestrator.adapters.vda5050.vehicles import SimVehicles
    from sim.scenario import load_scenario

    if not pace > 0:
        raise ConfigurationError(f"--pace {pace}: must be > 0 (vehicles run against the wall clock)")
    if not state_every > 0:
        raise ConfigurationError(f"--state-every {state_every}: must be > 0")
    url = BrokerUrl.parse(broker, "--broker")
    vehicles = SimVehicles(load_scenario(scenario), url, seed=seed, pace=pace, state_every=state_every)
    stop = threading.Event()
    # The handlers go in before the first vehicle says ONLINE: a SIGTERM right after it must still end
    # in OFFLINE, not in the default action's death and the broker's CONNECTIONBROKEN.
    with stop_on_signals(stop):
        try:
            vehicles.connect()
            names = ", ".join(f"{v.vehicle}" for v in vehicles.vehicles.values())
            typer.echo(f"{len(vehicles.vehicles)} vehicles on {url}: {names}", err=True)
            vehicles.run(stop, until=until)
        finally:
            vehicles.close()
    typer.echo(f"stopped at t={vehicles.fleet.now:.1f}s, {vehicles.published} states published", err=True)
