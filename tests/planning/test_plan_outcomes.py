import json

import pytest

from orchestrator.events import (
    PlannerCrashed,
    PlanningTimedOut,
    PlanNotFound,
    PlanProduced,
    decode_event,
    encode_event,
)
from orchestrator.planning.outcomes import (
    NoPlanFound,
    PlanFound,
    PlannerFailure,
    PlanningTimeout,
    outcome_event,
)

FOUND = PlanFound((("undock", "idmind"), ("dock", "idmind")), 2.0, "fd", "26.6", 0.1, "abc")


@pytest.mark.parametrize(
    ("outcome", "event_type"),
    [
        (FOUND, PlanProduced),
        (NoPlanFound("fd", "unsolvable", "abc", 0.2), PlanNotFound),
        (PlanningTimeout("fd", 60.0, "abc"), PlanningTimedOut),
        (PlannerFailure("fd", 31, "input error", "abc"), PlannerCrashed),
    ],
)
def test_each_outcome_becomes_one_event_that_round_trips(outcome, event_type):
    event = outcome_event(outcome, "mission-1", "plan-1")
    assert type(event) is event_type
    assert event.input_hash == "abc" and event.mission_id == "mission-1"
    name, version, text = encode_event(event)
    assert decode_event(name, version, json.loads(text), position=1) == event


def test_plan_produced_carries_the_plan_and_its_provenance():
    event = outcome_event(FOUND, "m", "p", problem="(define ...)")
    assert event.actions == (("undock", "idmind"), ("dock", "idmind"))
    assert (event.plan_id, event.cost, event.planner, event.planner_version, event.problem) == (
        "p",
        2.0,
        "fd",
        "26.6",
        "(define ...)",
    )
