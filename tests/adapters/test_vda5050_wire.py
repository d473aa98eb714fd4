"""VDA 5050 messages: what we send satisfies the official schemas; what is received is checked before it is read."""

from __future__ import annotations

import json

import pytest

from orchestrator.adapters.vda5050 import models as m
from orchestrator.adapters.vda5050.errors import ERROR_TYPE_OF, ERROR_TYPES, failure_kind
from orchestrator.adapters.vda5050.vehicles import SimVehicles
from orchestrator.adapters.vda5050.wire import (
    MessageRefused,
    Vehicle,
    decode,
    encode,
    parse_topic,
    schema_errors,
)
from orchestrator.errors import OrchestratorError
from orchestrator.robot import FAILURE_KINDS, MECHANICAL_ERROR, PATH_PLANNING_PROBLEM
from sim.scenario import load_scenario

ROBOT = Vehicle("amrorch", "idmind")
HEADER = {"headerId": 3, "timestamp": "2026-12-22T00:00:00.000Z", "manufacturer": "amrorch", "serialNumber": "idmind"}


def _order() -> m.Order:
    pick = m.Action(
        actionType="pick", actionId="case/a3", blockingType="HARD",
        actionParameters=[m.ActionParameter(key="loadId", value="box_1")],
    )  # fmt: skip
    return m.Order(
        **HEADER,
        orderId="case#1",
        orderUpdateId=2,
        nodes=[
            m.Node(nodeId="charging_station", sequenceId=4, nodePosition=m.NodePosition(x=1.0, y=2.0, mapId="map")),
            m.Node(
                nodeId="warehouse_1",
                sequenceId=6,
                actions=[pick],
                nodePosition=m.NodePosition(x=5.0, y=2.0, theta=0.5, mapId="map"),
            ),
        ],
        edges=[m.Edge(edgeId="case/a2", sequenceId=5, startNodeId="charging_station", endNodeId="warehouse_1")],
    )


def test_topic_layout_is_interface_version_manufacturer_serial_topic():
    assert ROBOT.topic("order") == "uagv/v2/amrorch/idmind/order"
    assert parse_topic("uagv/v2/acme/AGV-7/state") == (Vehicle("acme", "AGV-7"), "state")
    for bad in ("uagv/v1/acme/AGV-7/state", "uagv/v2/acme/state", "uagv/v2/acme/AGV-7/orders", "x/v2/a/b/state"):
        with pytest.raises(MessageRefused, match="is not uagv/v2/<manufacturer>/<serialNumber>/<topic>"):
            parse_topic(bad)
    with pytest.raises(OrchestratorError, match="no VDA 5050 topic 'status'"):
        ROBOT.topic("status")


def test_what_we_send_validates_against_the_official_schemas():
    order = json.loads(encode("order", _order()))
    assert schema_errors("order", order) == []
    assert order["nodes"][1]["actions"][0]["actionParameters"] == [{"key": "loadId", "value": "box_1"}]
    cancel = m.InstantActions(
        **HEADER, actions=[m.Action(actionType="cancelOrder", actionId="c1", blockingType="NONE")]
    )
    assert schema_errors("instantActions", json.loads(encode("instantActions", cancel))) == []
    connection = m.Connection(**HEADER, connectionState="CONNECTIONBROKEN")
    assert schema_errors("connection", json.loads(encode("connection", connection))) == []


def test_the_simulated_vehicles_messages_validate_against_the_official_schemas():
    vehicles = SimVehicles(load_scenario("lab"))
    v = vehicles.vehicles[sorted(vehicles.vehicles)[0]]
    state = json.loads(encode("state", vehicles.state(v)))
    assert schema_errors("state", state) == []
    assert state["lastNodeId"] == v.last_node and state["serialNumber"] == v.robot
    for topic, payload in (
        ("factsheet", vehicles._factsheet(v)),
        ("connection", vehicles._connection(v, "ONLINE")),
        ("visualization", encode("visualization", vehicles._visualization(v))),
    ):
        assert schema_errors(topic, json.loads(payload)) == [], topic


def test_encode_refuses_a_message_the_schema_does_not_allow():
    node = m.Node(nodeId="n", sequenceId=0, nodePosition=m.NodePosition(x=0.0, y=0.0, theta=4.0, mapId="map"))
    bad = m.Order(**HEADER, orderId="o", orderUpdateId=0, nodes=[node], edges=[])
    with pytest.raises(
        OrchestratorError, match=r"order we were about to send is invalid: nodes\.0\.nodePosition\.theta"
    ):
        encode("order", bad)


def _state(**change) -> bytes:
    state = {
        **HEADER, "version": "2.1.0", "orderId": "", "orderUpdateId": 0, "lastNodeId": "dock", "lastNodeSequenceId": 0,
        "nodeStates": [], "edgeStates": [], "driving": False, "actionStates": [],
        "batteryState": {"batteryCharge": 80.0, "charging": False}, "operatingMode": "AUTOMATIC", "errors": [],
        "safetyState": {"eStop": "NONE", "fieldViolation": False},
    }  # fmt: skip
    state.update(change)
    return json.dumps(state).encode()


def test_a_valid_received_state_is_read_into_its_model():
    state = decode("state", _state(actionStates=[{"actionId": "a1", "actionStatus": "FINISHED"}]), ROBOT)
    assert isinstance(state, m.State)
    assert state.actionStates[0].actionStatus == "FINISHED" and state.batteryState.batteryCharge == 80.0


@pytest.mark.parametrize(
    ("payload", "field"),
    [
        (_state(driving="yes"), "driving"),
        (_state(batteryState={"charging": False}), 'batteryState: "batteryCharge" is a required property'),
        (_state(actionStates=[{"actionId": "a1", "actionStatus": "DONE"}]), "actionStates.0.actionStatus"),
        (_state(operatingMode="TURBO"), "operatingMode"),
        (_state(errors=[{"errorType": "x"}]), 'errors.0: "errorLevel" is a required property'),
        (_state(serialNumber="other"), "serialNumber: 'other' is not the topic's vehicle"),
        (b"{not json", "not JSON"),
        (b"[1, 2]", "a JSON object is required"),
    ],
)
def test_an_invalid_received_message_is_refused_naming_the_robot_and_field(payload, field):
    with pytest.raises(MessageRefused) as caught:
        decode("state", payload, ROBOT)
    message = str(caught.value)
    assert message.startswith("VDA 5050 state from amrorch/idmind: ")
    assert field in message


def test_every_failure_kind_has_an_error_type_and_maps_back():
    for kind in FAILURE_KINDS:
        assert ERROR_TYPES[ERROR_TYPE_OF[kind]] == kind
    assert failure_kind("noRouteError", "FATAL") == PATH_PLANNING_PROBLEM
    assert failure_kind("vendorOverheated", "FATAL") == MECHANICAL_ERROR
    assert failure_kind("vendorDustyLens", "WARNING") is None
