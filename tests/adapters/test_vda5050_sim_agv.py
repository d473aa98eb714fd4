"""`amrorch sim agv` over a real broker: connection and factsheet retained, orders taken, the last will."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from orchestrator.adapters.vda5050 import models as m
from orchestrator.adapters.vda5050.mqtt import BrokerUrl, Link
from orchestrator.adapters.vda5050.wire import Vehicle, decode, encode

IDMIND = Vehicle("amrorch", "idmind")
HEADER = {"headerId": 0, "timestamp": "2026-12-22T00:00:00.000Z", "manufacturer": "amrorch", "serialNumber": "idmind"}


def _agv(broker: str, *args: str) -> subprocess.Popen:
    amrorch = str(Path(sys.executable).with_name("amrorch"))
    return subprocess.Popen(
        [amrorch, "sim", "agv", "--scenario", "lab", "--broker", broker, "--pace", "20", *args],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True,
    )  # fmt: skip


def _wait(link: Link, seen: dict, predicate, timeout: float = 60.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for topic, payload in link.drain():
            name = topic.rsplit("/", 1)[1]
            seen[name] = decode(name, payload, IDMIND)
        found = predicate(seen)
        if found:
            return found
        time.sleep(0.02)
    raise AssertionError(f"not seen within {timeout} s; last messages: {seen}")


def test_sim_agv_plays_the_scenarios_robots_as_vda5050_vehicles(broker):
    process = _agv(broker)
    link = Link(
        BrokerUrl.parse(broker),
        "test-master",
        [f"uagv/v2/amrorch/idmind/{t}" for t in ("state", "connection", "factsheet")],
    )
    try:
        seen: dict = {}
        _wait(
            link,
            seen,
            lambda s: "factsheet" in s and s.get("connection") and s["connection"].connectionState == "ONLINE",
        )
        assert {a.actionType for a in seen["factsheet"].protocolFeatures.agvActions} >= {
            "pick",
            "drop",
            "dock",
            "cancelOrder",
        }
        order = m.Order(
            **HEADER, orderId="o1", orderUpdateId=0,
            nodes=[m.Node(nodeId="dock", sequenceId=0, actions=[m.Action(actionType="undock", actionId="a1")]),
                   m.Node(nodeId="workstation_2", sequenceId=2)],
            edges=[m.Edge(edgeId="e1", sequenceId=1, startNodeId="dock", endNodeId="workstation_2")],
        )  # fmt: skip
        link.publish(IDMIND.topic("order"), encode("order", order))
        state = _wait(link, seen, lambda s: (st := s.get("state")) and st.lastNodeId == "workstation_2" and st)
        assert state.orderId == "o1" and state.actionStates[0].actionStatus == "FINISHED" and not state.driving
        link.publish(IDMIND.topic("order"), b'{"orderId": 5}')  # refused by the vehicle, which goes on
        state = _wait(link, seen, lambda s: s["state"].errors and s["state"])
        assert state.errors[0].errorType == "validationError" and "headerId" in (state.errors[0].errorDescription or "")
        os.killpg(process.pid, signal.SIGKILL)  # the broker sends the last will
        _wait(link, seen, lambda s: s["connection"].connectionState == "CONNECTIONBROKEN")
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
        process.wait()
        link.close()


def test_sim_agv_says_offline_when_stopped_and_refuses_a_bad_broker_url(broker):
    process = _agv(broker)
    link = Link(BrokerUrl.parse(broker), "test-master", [IDMIND.topic("connection")])
    try:
        seen: dict = {}
        _wait(link, seen, lambda s: s.get("connection") and s["connection"].connectionState == "ONLINE")
        process.send_signal(signal.SIGTERM)
        _wait(link, seen, lambda s: s["connection"].connectionState == "OFFLINE")
        assert process.wait(30) == 0
    finally:
        if process.poll() is None:
            process.kill()
        link.close()
    bad = _agv("http://127.0.0.1:1")
    _, err = bad.communicate(timeout=30)
    assert bad.returncode == 2 and b"--broker 'http://127.0.0.1:1': expected mqtt://HOST:PORT" in err
