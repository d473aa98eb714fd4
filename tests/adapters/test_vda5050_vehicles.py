"""The simulator as VDA 5050 vehicles, without a broker: orders, updates, node actions, instantActions."""

from __future__ import annotations

import json

from orchestrator.adapters.vda5050 import models as m
from orchestrator.adapters.vda5050.vehicles import SimVehicles
from orchestrator.adapters.vda5050.wire import encode, schema_errors
from sim.scenario import load_scenario

HEADER = {"headerId": 0, "timestamp": "2026-12-22T00:00:00.000Z", "manufacturer": "amrorch", "serialNumber": "idmind"}


def _node(name: str, seq: int, *actions: m.Action) -> m.Node:
    return m.Node(nodeId=name, sequenceId=seq, actions=list(actions))


def _order(update: int, nodes: list[m.Node], order_id: str = "o1") -> m.Order:
    edges = [
        m.Edge(edgeId=f"e{b.sequenceId - 1}", sequenceId=b.sequenceId - 1, startNodeId=a.nodeId, endNodeId=b.nodeId)
        for a, b in zip(nodes, nodes[1:])
    ]
    return m.Order(**HEADER, orderId=order_id, orderUpdateId=update, nodes=nodes, edges=edges)


def _run(vehicles: SimVehicles, seconds: float) -> None:
    end = vehicles.fleet.now + seconds
    while vehicles.fleet.now < end - 1e-9:
        vehicles.advance()
        vehicles.fleet.run_until(min(end, vehicles.fleet.now + 0.5))
    vehicles.advance()


def _states(vehicles: SimVehicles) -> dict[str, str]:
    return {a.actionId: a.actionStatus for a in vehicles.vehicles["idmind"].action_states.values()}


def test_a_vehicle_runs_an_order_and_its_updates_stitched_at_the_base_node():
    vehicles = SimVehicles(load_scenario("lab"))
    v = vehicles.vehicles["idmind"]
    assert v.last_node == "dock"
    vehicles.order(v, _order(0, [_node("dock", 0, m.Action(actionType="undock", actionId="a1"))]))
    _run(vehicles, 10.0)
    assert _states(vehicles) == {"a1": "FINISHED"}
    pick = m.Action(actionType="pick", actionId="a3", actionParameters=[m.ActionParameter(key="loadId", value="box")])
    vehicles.order(v, _order(1, [_node("dock", 0), _node("workstation_2", 2, pick)]))
    state = vehicles.state(v)
    assert [n.nodeId for n in state.nodeStates] == ["workstation_2"] and state.edgeStates[0].edgeId == "e1"
    _run(vehicles, 120.0)
    state = vehicles.state(v)
    assert (state.lastNodeId, state.lastNodeSequenceId, state.nodeStates, state.driving) == (
        "workstation_2",
        2,
        [],
        False,
    )
    assert _states(vehicles) == {"a1": "FINISHED", "a3": "FINISHED"}
    assert [load.loadType for load in state.loads or []] == ["box"]
    result = json.loads(v.action_states["a3"].resultDescription or "{}")
    assert result["components"] == [state.loads[0].loadId]
    assert schema_errors("state", json.loads(encode("state", state))) == []
    # The same update again, or an action id already run, is not run again.
    began = vehicles._next_handle
    vehicles.order(v, _order(1, [_node("dock", 0), _node("workstation_2", 2, pick)]))
    vehicles.order(v, _order(2, [_node("workstation_2", 2, pick)]))
    _run(vehicles, 5.0)
    assert vehicles._next_handle == began and vehicles.state(v).orderUpdateId == 2


def test_an_update_that_does_not_start_at_the_base_node_is_refused_with_an_error():
    vehicles = SimVehicles(load_scenario("lab"))
    v = vehicles.vehicles["idmind"]
    vehicles.order(v, _order(0, [_node("dock", 0)]))
    vehicles.order(v, _order(1, [_node("warehouse_1", 4), _node("workstation_2", 6)]))
    errors = vehicles.state(v).errors
    assert [e.errorType for e in errors] == ["orderUpdateError"]
    assert "last base node dock (0)" in (errors[0].errorDescription or "")
    vehicles.order(v, _order(0, [_node("nowhere", 0)], order_id="o2"))
    assert vehicles.state(v).errors[-1].errorType == "orderError"


def test_cancel_order_stops_the_drive_and_fails_the_actions_left():
    vehicles = SimVehicles(load_scenario("lab"))
    v = vehicles.vehicles["idmind"]
    vehicles.order(v, _order(0, [_node("dock", 0, m.Action(actionType="undock", actionId="a1"))]))
    _run(vehicles, 10.0)
    drop = m.Action(actionType="drop", actionId="a5", actionParameters=[m.ActionParameter(key="loadId", value="box")])
    vehicles.order(v, _order(1, [_node("dock", 0), _node("workstation_3", 2, drop)]))
    _run(vehicles, 3.0)
    assert vehicles.state(v).driving
    vehicles.instant(v, m.Action(actionType="cancelOrder", actionId="c1", blockingType="NONE"))
    _run(vehicles, 1.0)
    state = vehicles.state(v)
    assert (state.driving, state.nodeStates, state.lastNodeId) == (False, [], "dock")
    assert _states(vehicles) == {"a1": "FINISHED", "a5": "FAILED", "c1": "FINISHED"}
    vehicles.instant(v, m.Action(actionType="cancelOrder", actionId="c2", blockingType="NONE"))
    assert vehicles.state(v).errors[-1].errorType == "noOrderToCancel"


def test_pause_stops_driving_and_resume_drives_on():
    vehicles = SimVehicles(load_scenario("lab"))
    v = vehicles.vehicles["idmind"]
    vehicles.order(v, _order(0, [_node("dock", 0, m.Action(actionType="undock", actionId="a1"))]))
    _run(vehicles, 10.0)
    vehicles.order(v, _order(1, [_node("dock", 0), _node("workstation_2", 2)]))
    _run(vehicles, 3.0)
    vehicles.instant(v, m.Action(actionType="startPause", actionId="p1", blockingType="HARD"))
    _run(vehicles, 2.0)
    paused_at = vehicles.fleet.robots["idmind"].pose
    _run(vehicles, 5.0)
    state = vehicles.state(v)
    assert state.paused and not state.driving and vehicles.fleet.robots["idmind"].pose == paused_at
    vehicles.instant(v, m.Action(actionType="stopPause", actionId="p2", blockingType="HARD"))
    _run(vehicles, 120.0)
    assert vehicles.state(v).lastNodeId == "workstation_2"


def test_a_failed_drive_is_a_fatal_error_naming_the_edge():
    vehicles = SimVehicles(load_scenario("lab"))
    v = vehicles.vehicles["idmind"]
    vehicles.order(v, _order(0, [_node("dock", 0), _node("workstation_2", 2)]))  # still docked
    _run(vehicles, 1.0)
    state = vehicles.state(v)
    assert [(e.errorType, e.errorLevel, e.reference("edgeId")) for e in state.errors] == [
        ("softwareError", "FATAL", "e1")
    ]
    assert state.nodeStates == [] and state.lastNodeId == "dock"
