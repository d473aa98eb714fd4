"""Case 4.1 over VDA 5050: the daemon's missions drive `amrorch sim agv` vehicles through a real broker."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from orchestrator.adapters.vda5050.bridge import VdaBridge, vda_world_factory
from orchestrator.adapters.vda5050.fleet import vda_fleet
from orchestrator.events import ActionAccepted, ActionEnded, InventoryChanged, VdaMessageSent
from orchestrator.knowledge.bootstrap import ensure_world_loaded
from orchestrator.knowledge.rules import RecoveryRules
from orchestrator.replay.verify import verify
from orchestrator.runtime.cases import case_4_1
from orchestrator.runtime.lockstep import Lockstep
from orchestrator.runtime.scripts import Script
from orchestrator.store import open_store

pytestmark = pytest.mark.slow  # a broker, simulated vehicles and daemons in processes of their own

PACE = 20.0


def _agv(broker: str, scenario: str) -> subprocess.Popen:
    amrorch = str(Path(sys.executable).with_name("amrorch"))
    return subprocess.Popen(
        [amrorch, "sim", "agv", "--scenario", scenario, "--broker", broker, "--pace", str(PACE), "--state-every", "0.2"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True,
    )  # fmt: skip


def _paced(loop: Lockstep, done, limit: float = 120.0) -> None:
    """Step the loop at PACE sim seconds per wall second (the vehicles' pace) until `done()`."""
    wall0, sim0 = time.monotonic(), loop.now
    while not done():
        if time.monotonic() - wall0 > limit:
            raise AssertionError(f"not done after {limit} wall seconds (sim t={loop.now:.1f})")
        ahead = (loop.now - sim0) / PACE - (time.monotonic() - wall0)
        if ahead > 0:
            time.sleep(ahead)
        loop.step()


def _online(world: VdaBridge, timeout: float = 30.0) -> None:
    """Step the bridge at t=0 until every vehicle has sent its first state."""
    deadline = time.monotonic() + timeout
    while any(r.state is None for r in world.robots.values()):
        assert time.monotonic() < deadline, "the vehicles sent no state"
        world.step_to(world.now)
        time.sleep(0.05)


@pytest.fixture
def vehicles(broker):
    process = _agv(broker, "case_4_1")
    yield process
    if process.poll() is None:
        os.killpg(process.pid, signal.SIGKILL)
    process.wait()


def test_case_4_1_over_vda5050_ends_as_in_the_simulator_and_replays_identically(broker, vehicles, any_url):
    case = case_4_1()
    fleet = vda_fleet(f"vda5050:{broker}", case.scenario, "idmind=amrorch/idmind")
    store = open_store(any_url)
    ensure_world_loaded(store)
    world = vda_world_factory(fleet, pace=PACE)(store, None)
    assert isinstance(world, VdaBridge) and not world.resumed
    _online(world)
    loop = Lockstep(
        store, world, tick_period=case.policy.tick_period, script=Script(case.inputs), rules=RecoveryRules.load()
    )
    loop.start_mission(case.mission_id, case.robot, case.orders, case.policy)
    try:
        _paced(loop, lambda: not loop.drivers)
    finally:
        world.close()
    end = loop.ended[case.mission_id]
    assert end.outcome == "completed", end
    assert end.delivered == ("order_1",)
    records = store.read_all(1)
    loads = [r.event for r in records if isinstance(r.event, InventoryChanged)]
    assert loads[0].previous_location == "workstation_2" and loads[0].location == "idmind"  # Eq. (1)-(2c)'s choice
    assert loads[-1].location == "workstation_1"
    sent = [r.event for r in records if isinstance(r.event, VdaMessageSent) and r.event.topic == "order"]
    assert len({e.message["orderId"] for e in sent}) >= 1
    updates = [e.message["orderUpdateId"] for e in sent if e.message["orderId"] == sent[0].message["orderId"]]
    assert updates == list(range(len(updates)))
    accepted = {r.event.action_id for r in records if isinstance(r.event, ActionAccepted)}
    ended = {r.event.action_id: r.event.status for r in records if isinstance(r.event, ActionEnded)}
    # The first plan's undock is halted by the recovery (as in the simulator); every other command succeeds.
    assert ended.pop("case-4-1/a1") == "HALTED"
    assert set(ended.values()) == {"SUCCESS"} and accepted >= set(ended)
    reports = verify(store, case.mission_id)
    assert all(r.identical for r in reports), [r.describe() for r in reports]
    store.close()
    amrorch = str(Path(sys.executable).with_name("amrorch"))
    cli = subprocess.run([amrorch, "replay", "--all", "--verify", "--db", any_url], capture_output=True)
    assert cli.returncode == 0, cli.stdout.decode() + cli.stderr.decode()
