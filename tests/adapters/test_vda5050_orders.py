"""Master control's bookkeeping per vehicle: order updates stitched at the base node, and how a state ends a command."""

from __future__ import annotations

from orchestrator.adapters.vda5050 import models as m
from orchestrator.adapters.vda5050.orders import Command, VehicleOrder
from orchestrator.robot import OBJECT_NOT_FOUND, PATH_PLANNING_PROBLEM, SOFTWARE_ERROR

POSITIONS = {n: m.NodePosition(x=float(i), y=0.0, mapId="map") for i, n in enumerate(("dock", "w1", "ws2"))}
HEADER = {"headerId": 0, "timestamp": "2026-12-22T00:00:00.000Z", "manufacturer": "amrorch", "serialNumber": "r"}


def _state(**kw) -> m.State:
    base = {"orderId": "m/o1", "orderUpdateId": 0, "lastNodeId": "dock", "lastNodeSequenceId": 0, "driving": False,
            "batteryState": m.BatteryState(batteryCharge=90.0, charging=False)}  # fmt: skip
    return m.State(**HEADER, **{**base, **kw})


def _error(error_type: str, **refs: str) -> m.Error:
    references = [m.ErrorReference(referenceKey=k, referenceValue=v) for k, v in refs.items()]
    return m.Error(errorType=error_type, errorLevel="FATAL", errorDescription="why", errorReferences=references)


def test_commands_become_updates_of_one_order_stitched_at_the_base_node():
    order = VehicleOrder("r")
    undock = Command("m/a1", "m", "undock", {"r": "r"}, 10)
    nodes, edges = order.plan(undock, "dock", POSITIONS)
    assert (undock.order_id, undock.update_id) == ("m/o1", 0)
    assert [(n.nodeId, n.sequenceId, [a.actionType for a in n.actions]) for n in nodes] == [("dock", 0, ["undock"])]
    assert edges == [] and nodes[0].actions[0].actionId == "m/a1" and nodes[0].nodePosition == POSITIONS["dock"]
    move = Command("m/a2", "m", "move_base", {"source": "dock", "destination": "w1", "r": "r"}, 11)
    nodes, edges = order.plan(move, "dock", POSITIONS)
    assert move.update_id == 1 and [(n.nodeId, n.sequenceId) for n in nodes] == [("dock", 0), ("w1", 2)]
    assert [(e.edgeId, e.sequenceId, e.startNodeId, e.endNodeId) for e in edges] == [("m/a2", 1, "dock", "w1")]
    pick = Command("m/a3", "m", "wait_until_loading", {"l": "w1", "o": "box_1", "r": "r"}, 12)
    nodes, _ = order.plan(pick, "w1", POSITIONS)
    assert pick.update_id == 2 and (nodes[0].nodeId, nodes[0].sequenceId) == ("w1", 2)
    action = nodes[0].actions[0]
    assert (action.actionType, action.parameter("loadId"), action.parameter("location")) == ("pick", "box_1", "w1")
    order.open = False  # a failure or a cancel ended it: the next command opens a new order where the vehicle is
    again = Command("m/a4", "m", "move_base", {"source": "w1", "destination": "ws2", "r": "r"}, 13)
    nodes, _ = order.plan(again, "w1", POSITIONS)
    assert (again.order_id, again.update_id, nodes[0].sequenceId) == ("m/o2", 0, 0)


def test_a_state_ends_a_drive_when_it_reaches_the_node_or_names_its_edge_in_an_error():
    move = Command("m/a2", "m", "move_base", {"destination": "w1"}, 1, "m/o1", 1, "w1", 2, sent=True, accepted=True)
    assert move.taken_up(_state(orderUpdateId=1)) and not move.taken_up(_state(orderUpdateId=0))
    assert move.ended(_state(orderUpdateId=1, driving=True)) is None
    assert move.ended(_state(orderUpdateId=1, lastNodeId="w1", lastNodeSequenceId=2)).status == "SUCCESS"
    failed = move.ended(_state(orderUpdateId=1, errors=[_error("noRouteError", edgeId="m/a2")]))
    assert (failed.status, failed.failure_kind, failed.detail) == (
        "FAILURE",
        PATH_PLANNING_PROBLEM,
        "noRouteError: why",
    )


def test_a_state_ends_an_action_by_its_action_state_with_the_result_and_the_error_mapped():
    pick = Command("m/a3", "m", "wait_until_loading", {"l": "w1"}, 1, "m/o1", 2, sent=True, accepted=True)
    running = m.ActionState(actionId="m/a3", actionStatus="RUNNING")
    assert pick.ended(_state(orderUpdateId=2, actionStates=[running])) is None
    done = m.ActionState(actionId="m/a3", actionStatus="FINISHED", resultDescription='{"components": ["box_1"]}')
    outcome = pick.ended(_state(orderUpdateId=2, actionStates=[done]))
    assert (outcome.status, outcome.data) == ("SUCCESS", {"components": ["box_1"]})
    failed = m.ActionState(actionId="m/a3", actionStatus="FAILED", resultDescription="no box")
    outcome = pick.ended(
        _state(orderUpdateId=2, actionStates=[failed], errors=[_error("loadNotFound", actionId="m/a3")])
    )
    assert (outcome.status, outcome.failure_kind) == ("FAILURE", OBJECT_NOT_FOUND)
    outcome = pick.ended(_state(orderUpdateId=2, actionStates=[failed]))
    assert (outcome.status, outcome.failure_kind, outcome.detail) == ("FAILURE", SOFTWARE_ERROR, "no box")


def test_a_refused_update_is_a_software_error_and_a_cancel_acknowledged_halts():
    move = Command("m/a2", "m", "move_base", {"destination": "w1"}, 1, "m/o1", 1, "w1", 2, sent=True)
    refusal = _error("orderUpdateError", orderId="m/o1")
    outcome = move.refused(_state(orderUpdateId=0, errors=[refusal]))
    assert (outcome.status, outcome.failure_kind) == ("FAILURE", SOFTWARE_ERROR)
    assert move.refused(_state(orderUpdateId=0, errors=[_error("orderError", orderId="other/o1")])) is None
    move.accepted, move.cancel_id = True, "m/a2/cancel"
    cancel = m.ActionState(actionId="m/a2/cancel", actionStatus="FINISHED")
    assert move.ended(_state(orderUpdateId=1, driving=False, actionStates=[cancel])).status == "HALTED"


def test_an_order_sent_before_is_followed_on_takeover():
    order = VehicleOrder("r")
    order.follow({"headerId": 7, "orderId": "m/o3", "orderUpdateId": 4,
                  "nodes": [{"nodeId": "w1", "sequenceId": 6}, {"nodeId": "ws2", "sequenceId": 8}], "edges": []})  # fmt: skip
    assert (order.order_id, order.update_id, order.base_node, order.base_sequence, order.open) == (
        "m/o3",
        4,
        "ws2",
        8,
        True,
    )
    assert order.next_header("order") == 8
    nxt = Command("m/a9", "m", "dock", {"r": "r"}, 1)
    nodes, _ = order.plan(nxt, "ws2", POSITIONS)
    assert (nxt.order_id, nxt.update_id, nodes[0].sequenceId) == ("m/o3", 5, 8)
