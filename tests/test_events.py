"""The event catalogue: encoding, decoding, the fast slot builder used by readers."""

from __future__ import annotations

import dataclasses

import pytest

from orchestrator.errors import EventDecodingError, EventEncodingError
from orchestrator.events import (
    CancellationRequested,
    MissionCancelled,
    MissionUpdated,
    PlanProduced,
    RobotServiceChanged,
    TaskAssigned,
    TaskReassigned,
    TreeTicked,
    current_decoders,
    decode_event,
    encode_event,
    end_event_types,
    registered_event_types,
)


def test_round_trip_restores_nested_tuples():
    event = TreeTicked("m1", 3, 2, (("A/B", "IDLE", "RUNNING"),))
    event_type, version, text = encode_event(event)
    import json

    assert decode_event(event_type, version, json.loads(text), 1) == event


def test_fast_builder_gives_an_equal_frozen_event():
    build, _version, _converters = current_decoders()["PlanProduced"]
    payload = {
        "mission_id": "m",
        "plan_id": "p",
        "actions": (("dock", "r"),),
        "cost": 1.0,
        "planner": "x",
        "planner_version": "1",
        "wall_time": 0.1,
        "input_hash": "h",
        "problem": "",
    }
    event = build(payload)
    assert event == PlanProduced(**payload) and hash(event) == hash(PlanProduced(**payload))
    with pytest.raises(dataclasses.FrozenInstanceError):
        event.cost = 2.0  # type: ignore[misc]


def test_fast_builder_falls_back_for_defaults_and_rejects_misfits():
    build, _, _ = current_decoders()["PlanProduced"]
    short = {
        "mission_id": "m",
        "plan_id": "p",
        "actions": (),
        "cost": 1.0,
        "planner": "x",
        "planner_version": "1",
        "wall_time": 0.1,
        "input_hash": "h",
    }
    assert build(short).problem == ""  # the default, through the class
    with pytest.raises(TypeError):
        build({**short, "nope": 1})
    with pytest.raises(EventDecodingError, match="position 7"):
        decode_event("PlanProduced", 1, {**short, "nope": 1}, 7)


def test_encoding_something_that_is_not_an_event_is_refused():
    assert "GoalAccepted" in registered_event_types()
    with pytest.raises(EventEncodingError, match="not a registered event type"):
        encode_event(object())  # type: ignore[arg-type]


def test_a_v1_simulation_started_is_upcast_with_no_world_position():
    from orchestrator.events import SimulationStarted, decode_event

    event = decode_event(
        "SimulationStarted", 1, {"mission_id": "m", "scenario": "lab", "seed": 3, "max_sim_time": 900.0}, position=7
    )
    assert event == SimulationStarted("m", "lab", 3, 900.0, None, {}) and event.schema_version == 3


def test_a_v2_policy_is_upcast_with_the_battery_reserve_and_deadline_margin():
    from orchestrator.events import PolicyConfigured

    v2 = {"name": "default", "planning_attempts": 3, "help_timeout": 30.0}
    event = decode_event("PolicyConfigured", 2, v2, position=4)
    assert (event.help_timeout, event.battery_reserve, event.deadline_margin) == (30.0, 0.05, 120.0)
    assert event.high_priority_classes == ("urgent",)
    assert event.schema_version == 4 and decode_event("PolicyConfigured", 1, {}, position=1) == PolicyConfigured()


def test_a_v3_policy_is_upcast_with_the_one_sim_time_limit_there_was():
    v3 = {"name": "default", "help_timeout": 30.0, "battery_reserve": 0.1}
    event = decode_event("PolicyConfigured", 3, v3, position=4)
    assert (event.max_sim_time, event.battery_reserve, event.schema_version) == (1800.0, 0.1, 4)


def test_a_vda_message_sent_round_trips_and_is_an_input():
    import json

    from orchestrator.events import VdaMessageSent, input_event_types

    message = {"orderId": "m/o1", "orderUpdateId": 2, "nodes": [{"nodeId": "dock", "sequenceId": 0}]}
    event = VdaMessageSent("idmind", "order", "m/a3", message)
    event_type, version, text = encode_event(event)
    assert event_type == "VdaMessageSent" and "VdaMessageSent" in input_event_types()
    assert decode_event(event_type, version, json.loads(text), 1) == event


@pytest.mark.parametrize(
    "event",
    [
        TaskAssigned("m1", "amr_01", ({"robot": "amr_01", "travel": 1.5, "excluded": ""},), 7, {"queue_limit": 10}),
        TaskReassigned("m1", "amr_01", "amr_02", "out of service (wheel)", (), 9, {}),
        RobotServiceChanged("amr_01", False, "ana", "wheel", ("m0-h1",)),
        CancellationRequested("m1", "ana", "line stopped"),
        MissionUpdated("m1", "HighPriority", 120.0, "ana"),
        MissionCancelled("m1", "cancelled by ana", ("o1",)),
    ],
)
def test_dispatch_and_lifecycle_events_round_trip(event):
    import json

    event_type, version, text = encode_event(event)
    assert decode_event(event_type, version, json.loads(text), 1) == event


def test_operator_commands_are_inputs_and_a_cancellation_ends_its_stream():
    assert RobotServiceChanged.is_input and CancellationRequested.is_input and MissionUpdated.is_input
    assert not TaskAssigned.is_input and not TaskReassigned.is_input  # re-derived by replay
    assert MissionCancelled.ends_stream and "MissionCancelled" in end_event_types()
