"""The bridge against `amrorch sim agv` on a real broker: commands from the log, reports into it, links lost."""

from __future__ import annotations

import os
import signal
import time

import pytest

from orchestrator.adapters.vda5050.bridge import VdaBridge
from orchestrator.adapters.vda5050.fleet import vda_fleet
from orchestrator.adapters.vda5050.mqtt import BrokerUrl, Link
from orchestrator.events import ActionAccepted, ActionEnded, ActionStarted, ObservationRecorded, VdaMessageSent
from orchestrator.robot import NETWORK_OUTAGE, SOFTWARE_ERROR
from orchestrator.runtime.appends import commit
from orchestrator.store import NewEvent, open_store
from orchestrator.vocabulary import mission_stream, robot_stream
from tests.adapters.test_vda5050_case import _agv, _online


@pytest.fixture
def agv(broker):
    process = _agv(broker, "lab")
    yield process
    if process.poll() is None:
        os.killpg(process.pid, signal.SIGKILL)
    process.wait()


@pytest.fixture
def bridge(broker, agv, tmp_path):
    store = open_store(f"sqlite:///{tmp_path / 'bridge.db'}")
    world = VdaBridge.start(store, vda_fleet(f"vda5050:{broker}", "lab", "idmind=amrorch/idmind"), pace=20.0)
    _online(world)
    yield world
    world.close()
    store.close()


def _command(world: VdaBridge, action: str, *args: str, n: int) -> str:
    action_id = f"t/a{n}"
    event = ActionStarted("t", "idmind", action, args, action_id)
    commit(world.store, {mission_stream("t"): [NewEvent(event, sim_time=world.now)]})
    return action_id


def _step_until(world: VdaBridge, predicate, timeout: float = 30.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        world.step_to(world.now + 0.1)
        found = [r.event for r in world.store.read_all(1) if predicate(r.event)]
        if found:
            return found
        time.sleep(0.02)
    raise AssertionError("not within the time")


def test_a_command_for_an_unknown_location_or_robot_fails_at_once(bridge):
    a1 = _command(bridge, "move_base", "dock", "the_moon", "idmind", n=1)
    ended = _step_until(bridge, lambda e: isinstance(e, ActionEnded) and e.action_id == a1)
    assert (ended[0].status, ended[0].failure_kind) == ("FAILURE", SOFTWARE_ERROR)
    assert "no location 'the_moon' on the map" in ended[0].detail


def test_a_vehicle_refusing_a_command_is_a_software_error(bridge):
    a1 = _command(bridge, "move_base", "dock", "warehouse_1", "idmind", n=1)  # still docked: the drive fails
    ended = _step_until(bridge, lambda e: isinstance(e, ActionEnded) and e.action_id == a1)
    assert (ended[0].status, ended[0].failure_kind) == ("FAILURE", SOFTWARE_ERROR)
    assert ended[0].detail.startswith("softwareError: idmind is docked")


def test_connection_broken_fails_the_running_command(bridge, agv):
    a1 = _command(bridge, "undock", "idmind", n=1)
    _step_until(bridge, lambda e: isinstance(e, ActionEnded) and e.action_id == a1)
    a2 = _command(bridge, "move_base", "dock", "warehouse_2", "idmind", n=2)
    _step_until(bridge, lambda e: isinstance(e, ActionAccepted) and e.action_id == a2)
    os.killpg(agv.pid, signal.SIGKILL)
    ended = _step_until(bridge, lambda e: isinstance(e, ActionEnded) and e.action_id == a2)
    assert (ended[0].status, ended[0].failure_kind) == ("FAILURE", NETWORK_OUTAGE)
    assert "CONNECTIONBROKEN" in ended[0].detail
    seen = [
        r.event.data["state"]
        for r in bridge.store.read_stream(robot_stream("idmind"))
        if isinstance(r.event, ObservationRecorded) and r.event.kind == "connection"
    ]
    assert seen == ["ONLINE", "CONNECTIONBROKEN"]


def test_an_invalid_state_is_logged_with_robot_and_field_and_dropped(bridge, broker, capsys):
    link = Link(BrokerUrl.parse(broker), "test-noise", [])
    try:
        link.publish("uagv/v2/amrorch/idmind/state", b'{"headerId": "one"}', wait=2.0)
        link.publish("uagv/v2/amrorch/idmind/nonsense", b"{}", wait=2.0)
    finally:
        link.close()
    deadline = time.monotonic() + 10
    while bridge.refused < 1 and time.monotonic() < deadline:
        bridge.step_to(bridge.now + 0.1)
        time.sleep(0.02)
    assert bridge.refused == 1
    out = capsys.readouterr()
    text = out.out + out.err
    assert "idmind" in text and "headerId" in text
    a1 = _command(bridge, "undock", "idmind", n=1)  # the bridge goes on
    assert _step_until(bridge, lambda e: isinstance(e, ActionEnded) and e.action_id == a1)[0].status == "SUCCESS"


def test_a_vehicle_that_went_connectionbroken_while_no_one_owned_the_world_fails_on_takeover(bridge, agv):
    a1 = _command(bridge, "undock", "idmind", n=1)
    _step_until(bridge, lambda e: isinstance(e, ActionEnded) and e.action_id == a1)
    a2 = _command(bridge, "move_base", "dock", "warehouse_2", "idmind", n=2)
    _step_until(bridge, lambda e: isinstance(e, ActionAccepted) and e.action_id == a2)
    bridge.close()  # the owner dies (nothing more is written) ...
    os.killpg(agv.pid, signal.SIGKILL)  # ... and the vehicle's link breaks before anyone takes over
    time.sleep(1.0)
    fleet = bridge.fleet
    successor = VdaBridge.resume(bridge.store, fleet, pace=20.0)
    try:
        assert successor.resumed and successor.robots["idmind"].command.action_id == a2
        ended = _step_until(successor, lambda e: isinstance(e, ActionEnded) and e.action_id == a2)
        assert (ended[0].status, ended[0].failure_kind) == ("FAILURE", NETWORK_OUTAGE)
        sent = [r.event for r in successor.store.read_all(1) if isinstance(r.event, VdaMessageSent)]
        assert [e.action_id for e in sent] == [a1, a2]  # nothing sent again
    finally:
        successor.close()


def test_an_order_recorded_as_sent_by_an_owner_that_died_before_sending_it_reaches_the_vehicle(bridge):
    from orchestrator.adapters.vda5050 import models as m
    from orchestrator.adapters.vda5050.orders import Command, VehicleOrder

    a1 = _command(bridge, "undock", "idmind", n=1)
    bridge.close()  # the owner records the order it is about to send, and dies before sending it:
    command = Command(a1, "t", "undock", {"r": "idmind"}, bridge.store.last_position())
    nodes, edges = VehicleOrder("idmind").plan(command, "dock", {})
    header = {
        "headerId": 0,
        "timestamp": "2026-12-22T00:00:00.000Z",
        "manufacturer": "amrorch",
        "serialNumber": "idmind",
    }
    order = m.Order(**header, orderId=command.order_id, orderUpdateId=0, nodes=nodes, edges=edges)
    sent = VdaMessageSent("idmind", "order", a1, order.model_dump(mode="json", exclude_none=True))
    commit(bridge.store, {robot_stream("idmind"): [NewEvent(sent, sim_time=bridge.now)]})
    successor = VdaBridge.resume(bridge.store, bridge.fleet, pace=20.0)
    try:
        ended = _step_until(successor, lambda e: isinstance(e, ActionEnded) and e.action_id == a1)
        assert ended[0].status == "SUCCESS"
        orders = [r.event for r in successor.store.read_all(1) if isinstance(r.event, VdaMessageSent)]
        assert len(orders) == 1  # sent again, not recorded again
    finally:
        successor.close()
