"""The HTTP API against a real daemon on loopback: goals, missions, idempotency, validation, operator answers."""

from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor

import httpx
import pytest

from orchestrator.events import HelpRequested
from orchestrator.replay import verify
from orchestrator.store import ANY_VERSION, open_store
from tests.service.conftest import GOAL, wait_for

API_ONLY = [{"workers.count": 0}]
#: An order for cylinders by type: the lab holds 5.
CYLINDERS = {"order_id": "c", "component_type": "cylinder", "destination": "workstation_3"}


def test_goal_is_accepted_and_the_mission_completes_with_its_events_in_the_api(running):
    response = running.client.post("/goals", json=GOAL)
    assert response.status_code == 201, response.text
    mission_id = response.json()["mission_id"]
    view = wait_for(lambda: (v := running.client.get(f"/missions/{mission_id}").json())["state"] == "completed" and v)
    assert view["delivered"] == ["o1"] and view["robot"] == "idmind" and view["plans"] == 1
    types = [e["event_type"] for e in running.client.get(f"/missions/{mission_id}/events").json()]
    assert types[:2] == ["PolicyConfigured", "GoalAccepted"]
    assert "PlanProduced" in types and types[-2:] == ["MissionCompleted", "TreeTicked"]
    (goal,) = running.client.get(f"/missions/{mission_id}/events", params={"from_version": 2, "limit": 1}).json()
    assert goal["event_type"] == "GoalAccepted" and goal["payload"]["robot"] == "idmind"
    assert goal["metadata"]["correlation_id"] == mission_id
    listed = wait_for(
        lambda: [
            m
            for m in running.client.get("/missions", params={"state": "completed"}).json()
            if m["mission_id"] == mission_id and m["state"] == "completed"
        ]
    )
    assert listed[0]["delivered"] == ["o1"]
    metrics = wait_for(
        lambda: (t := running.client.get("/metrics").text) and 'amrorch_missions{state="completed"} 1.0' in t and t
    )
    assert "amrorch_append_seconds_count" in metrics and "amrorch_ticks_total" in metrics
    assert "amrorch_missions_resumed_total 0.0" in metrics and "amrorch_leases_lost_total 0.0" in metrics


@pytest.mark.parametrize("running", API_ONLY, indirect=True)
def test_idempotency_key_returns_the_first_mission_and_writes_nothing(running):
    headers = {"Idempotency-Key": "req-1"}
    first = running.client.post("/goals", json=GOAL, headers=headers)
    position = running.client.get("/healthz").json()["log_position"]
    again = running.client.post("/goals", json=GOAL, headers=headers)
    assert first.status_code == 201 and again.status_code == 200
    assert again.json()["mission_id"] == first.json()["mission_id"]
    assert running.client.get("/healthz").json()["log_position"] == position
    other = dict(GOAL, orders=[dict(GOAL["orders"][0], destination="workstation_2")])
    conflict = running.client.post("/goals", json=other, headers=headers)
    assert conflict.status_code == 409 and "different goal" in conflict.json()["detail"]
    assert running.client.get("/healthz").json()["log_position"] == position


@pytest.mark.parametrize("running", API_ONLY, indirect=True)
def test_a_taken_mission_id_is_a_conflict(running):
    assert running.client.post("/goals", json=dict(GOAL, mission_id="m1")).status_code == 201
    response = running.client.post("/goals", json=dict(GOAL, mission_id="m1"))
    assert response.status_code == 409 and "m1" in response.json()["detail"]


@pytest.mark.parametrize("running", API_ONLY, indirect=True)
@pytest.mark.parametrize(
    ("change", "loc"),
    [
        ({"robot": "r2d2"}, ["body", "robot"]),
        ({"orders": [dict(GOAL["orders"][0], destination="moon")]}, ["body", "orders", 0, "destination"]),
        ({"orders": [dict(GOAL["orders"][0], component_type="sphere")]}, ["body", "orders", 0, "component_type"]),
        ({"orders": [dict(GOAL["orders"][0], component="cylinder_1")]}, ["body", "orders", 0, "component"]),
        ({"orders": [dict(GOAL["orders"][0], quantity=0)]}, ["body", "orders", 0, "quantity"]),
        ({"orders": [dict(GOAL["orders"][0], priority="Urgent")]}, ["body", "orders", 0, "priority"]),
        ({"orders": []}, ["body", "orders"]),
        # orders no plan can carry out: put down at a dock, one box twice, more cylinders than exist
        ({"orders": [dict(GOAL["orders"][0], destination="dock")]}, ["body", "orders", 0, "destination"]),
        (
            {"orders": [GOAL["orders"][0], dict(GOAL["orders"][0], order_id="o2", destination="workstation_3")]},
            ["body", "orders", 1, "component"],
        ),
        (
            {"orders": [dict(CYLINDERS, quantity=6)]},
            ["body", "orders", 0, "quantity"],
        ),
        (
            {"orders": [dict(CYLINDERS, order_id=f"c{i}", quantity=2) for i in range(3)]},
            ["body", "orders", 2, "quantity"],
        ),
        ({"mission_id": "no spaces please"}, ["body", "mission_id"]),
        ({"extra": 1}, ["body", "extra"]),
    ],
)
def test_an_invalid_goal_is_refused_with_422_naming_the_field(running, change, loc):
    before = running.client.get("/healthz").json()["log_position"]
    response = running.client.post("/goals", json={**GOAL, **change})
    assert response.status_code == 422
    assert loc in [d["loc"] for d in response.json()["detail"]]
    assert running.client.get("/healthz").json()["log_position"] == before


@pytest.mark.parametrize("running", API_ONLY, indirect=True)
def test_malformed_json_is_422_and_an_unknown_mission_is_404(running):
    response = running.client.post("/goals", content=b"{robot:", headers={"content-type": "application/json"})
    assert response.status_code == 422 and response.json()["detail"][0]["type"] == "json_invalid"
    assert running.client.get("/missions/nope").status_code == 404
    assert running.client.get("/missions", params={"state": "lost"}).json()["detail"][0]["loc"] == ["query", "state"]
    assert running.client.get("/missions/nope/events").status_code == 404


@pytest.mark.parametrize("running", API_ONLY, indirect=True)
def test_operator_answer_is_recorded_once_then_409_and_unknown_requests_are_404(running):
    mission_id = running.client.post("/goals", json=GOAL).json()["mission_id"]
    with open_store(running.db_url) as store:
        store.append(
            f"mission-{mission_id}",
            [HelpRequested(mission_id, "h1", "box missing", ("confirm", "partial", "abort"))],
            ANY_VERSION,
        )
    answer = running.client.post("/operator/requests/h1", json={"action": "partial"})
    assert answer.status_code == 422 and answer.json()["detail"][0]["loc"] == ["body", "quantity"]
    wrong = running.client.post(
        "/operator/requests/h1", json={"action": "change_destination", "destination": "workstation_2"}
    )
    assert wrong.status_code == 422 and wrong.json()["detail"][0]["loc"] == ["body", "action"]
    ok = running.client.post("/operator/requests/h1", json={"action": "partial", "quantity": 1})
    assert ok.status_code == 200, ok.text
    position = running.client.get("/healthz").json()["log_position"]
    again = running.client.post("/operator/requests/h1", json={"action": "abort"})
    assert again.status_code == 409
    assert running.client.get("/healthz").json()["log_position"] == position
    with open_store(running.db_url) as store:
        answers = [r.event for r in store.read_stream(f"mission-{mission_id}") if r.event_type == "OperatorResponded"]
    assert [(a.request_id, a.action, a.quantity) for a in answers] == [("h1", "partial", 1)]
    view = wait_for(
        lambda: (v := running.client.get(f"/missions/{mission_id}").json())["help_requests"][0]["answered"] and v
    )
    assert view["help_requests"][0]["request_id"] == "h1"
    assert running.client.post("/operator/requests/h9", json={"action": "confirm"}).status_code == 404


@pytest.mark.parametrize("running", API_ONLY, indirect=True)
def test_openapi_document_lists_the_endpoints(running):
    paths = running.client.get("/openapi.json").json()["paths"]
    for path in (
        "/goals",
        "/missions",
        "/missions/{mission_id}",
        "/missions/{mission_id}/events",
        "/events/stream",
        "/operator/requests/{request_id}",
        "/healthz",
        "/metrics",
    ):
        assert path in paths


SIX_BOXES = {
    "robot": "idmind",
    "mission_id": "six",
    "orders": [
        {
            "order_id": "o1",
            "component_type": "box",
            "component": "box_1",
            "destination": "workstation_1",
            "quantity": 6,
            "priority": "HighPriority",
            "time_constraint": "TightSchedule",
        }
    ],
}


@pytest.mark.slow
@pytest.mark.parametrize("running", [{"fleet.source": "sim:case_4_1"}], indirect=True)
def test_a_waiting_mission_takes_the_operator_answer_given_over_http(running):
    # box_1 is not at warehouse_1 and no equivalent six boxes exist: Table 2 rule 6, CallHelp.
    running.client.post("/goals", json=SIX_BOXES).raise_for_status()
    view = wait_for(lambda: (v := running.client.get("/missions/six").json())["help_requests"] and v)
    assert view["recoveries"] == [{"failure_id": "six-f1", "strategy": "CallHelp", "rule": "Table2Rule6"}]
    (request,) = view["help_requests"]
    assert (
        running.client.post(
            f"/operator/requests/{request['request_id']}", json={"action": "abort", "note": "no boxes today"}
        ).status_code
        == 200
    )
    done = wait_for(lambda: (v := running.client.get("/missions/six").json())["state"] == "aborted" and v)
    assert "aborted the mission" in done["reason"] and done["help_requests"][0]["answered"]
    again = running.client.post(f"/operator/requests/{request['request_id']}", json={"action": "confirm"})
    assert again.status_code == 409
    metrics = wait_for(
        lambda: (t := running.client.get("/metrics").text) and 'amrorch_missions{state="aborted"} 1.0' in t and t
    )
    assert 'amrorch_failures_total{kind="ObjectNotFound"} 1.0' in metrics
    assert 'amrorch_recovery_decisions_total{strategy="CallHelp"} 1.0' in metrics


def test_the_next_goal_for_a_robot_waits_and_continues_in_the_same_world(running):
    to_ws2 = {"robot": "idmind", "orders": [dict(GOAL["orders"][0], order_id="o2", destination="workstation_2")]}
    first = running.client.post("/goals", json=dict(GOAL, mission_id="one")).json()["mission_id"]
    second = running.client.post("/goals", json=dict(to_ws2, mission_id="two")).json()["mission_id"]
    done = wait_for(
        lambda: (v := running.client.get(f"/missions/{second}").json())["state"] in ("completed", "aborted") and v
    )
    one = running.client.get(f"/missions/{first}/events").json()
    two = running.client.get(f"/missions/{second}/events").json()
    assert done["state"] == "completed" and done["delivered"] == ["o2"]
    # box_1 is fetched where mission one left it, in the one world both ran in, whose clock went on.
    plan = next(e for e in two if e["event_type"] == "PlanProduced")["payload"]["actions"]
    assert ["wait_until_loading", "workstation_1", "box_1", "idmind"] in plan
    assert two[2]["position"] > one[-1]["position"] and two[2]["sim_time"] >= one[-1]["sim_time"]
    world = running.client.get("/world").json()
    assert world["sim_time"] >= two[-1]["sim_time"] and world["owner"] and world["pace"] == "max"


@pytest.mark.slow
@pytest.mark.parametrize("running", [{"fleet.source": "sim:case_4_1", "fleet.pace": 10.0}], indirect=True)
def test_of_concurrent_answers_exactly_one_is_taken_and_the_log_replays_identically(running):
    running.client.post("/goals", json=SIX_BOXES).raise_for_status()
    view = wait_for(lambda: (v := running.client.get("/missions/six").json())["help_requests"] and v, timeout=120)
    request_id = view["help_requests"][0]["request_id"]
    barrier = threading.Barrier(8)

    def answer(n: int) -> int:
        with httpx.Client(base_url=running.url, timeout=30) as client:
            barrier.wait()
            return client.post(
                f"/operator/requests/{request_id}", json={"action": "retry", "operator": f"op{n}"}
            ).status_code

    with ThreadPoolExecutor(8) as pool:
        codes = sorted(pool.map(answer, range(8)))
    assert codes == [200] + [409] * 7, codes
    # the retry fails again (box_1 is still missing): a second request, answered with abort, ends the mission
    second = wait_for(
        lambda: len((v := running.client.get("/missions/six").json())["help_requests"]) == 2 and v, timeout=120
    )
    last = second["help_requests"][1]["request_id"]
    assert running.client.post(f"/operator/requests/{last}", json={"action": "abort"}).status_code == 200
    wait_for(lambda: running.client.get("/missions/six").json()["state"] == "aborted", timeout=120)
    late = running.client.post(f"/operator/requests/{request_id}", json={"action": "confirm"})
    assert late.status_code == 409
    with open_store(running.db_url) as store:
        answers = [r.event for r in store.read_stream("mission-six") if r.event_type == "OperatorResponded"]
        reports = verify(store)
    assert [(a.request_id, a.action) for a in answers] == [(request_id, "retry"), (last, "abort")]
    assert all(r.identical for r in reports), reports
