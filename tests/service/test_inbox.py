"""The operator's inbox (GET /operator/requests): newest first, Fig. 14's fields from the world model, states."""

from __future__ import annotations

import pytest

from orchestrator.events import FailureDetected, HelpRequested
from orchestrator.knowledge.world import WorldModel
from orchestrator.service.inbox import component_facts, request_card
from orchestrator.store import ANY_VERSION, open_store
from tests.service.conftest import GOAL, wait_for

API_ONLY = [{"workers.count": 0}]
OPTIONS = ("confirm", "retry", "partial", "change_destination", "abort")
LOADING = ("wait_until_loading", "warehouse_1", "box_1", "idmind")


def test_component_facts_read_shelf_and_parts_per_box_from_the_lab_world():
    facts = component_facts(WorldModel.lab())
    box = facts["box_1"]
    assert (box.type, box.location, box.shelf, box.parts_per_box) == ("box", "warehouse_1", 12, 10)
    assert facts["box_ws2_01"].location == "workstation_2" and facts["box_ws2_01"].shelf is None


def test_a_card_names_the_component_where_it_was_to_be_loaded_and_the_other_destinations():
    request = {
        "request_id": "m-h1",
        "robot": "idmind",
        "reason": "ObjectNotFound: box_1 is not at warehouse_1",
        "task": list(LOADING),
        "order": {"order_id": "o1", "component": "box_1", "component_type": "box", "quantity": 6,
                  "destination": "workstation_1"},
    }  # fmt: skip
    locations = ["dock", "warehouse_1", "workstation_1", "workstation_2"]
    card = request_card(request, component_facts(WorldModel.lab()), locations)
    assert (card["component"], card["code"], card["component_type"]) == ("box_1", "box_1", "box")
    assert (card["location"], card["shelf"], card["parts_per_box"], card["quantity"]) == ("warehouse_1", 12, 10, 6)
    assert card["destinations"] == ["dock", "warehouse_1", "workstation_2"]
    assert card["message"].startswith("idmind needs help while doing wait_until_loading warehouse_1 box_1 idmind")


def test_a_request_without_a_failure_or_order_still_gets_a_card():
    card = request_card({"request_id": "h", "reason": "mission aborted: stuck"}, {}, ["dock"])
    assert card["component"] is None and card["location"] is None and card["quantity"] is None
    assert card["message"] == "the robot needs help: mission aborted: stuck"


@pytest.mark.parametrize("running", API_ONLY, indirect=True)
def test_inbox_lists_pending_requests_newest_first_with_fig14_fields_and_moves_answered_ones(running):
    mission_id = running.client.post("/goals", json=dict(GOAL, mission_id="m1")).json()["mission_id"]
    with open_store(running.db_url) as store:
        stream = f"mission-{mission_id}"
        store.append(stream, [FailureDetected(mission_id, "f1", "monitor", LOADING, "box_1 missing", "ObjectNotFound")],
                     ANY_VERSION)  # fmt: skip
        store.append(stream, [HelpRequested(mission_id, "h1", "ObjectNotFound: box_1 missing", OPTIONS)], ANY_VERSION)
        store.append(stream, [HelpRequested(mission_id, "h2", "second", OPTIONS)], ANY_VERSION)
    pending = wait_for(lambda: (r := running.client.get("/operator/requests").json()) and len(r) == 2 and r)
    assert [r["request_id"] for r in pending] == ["h2", "h1"]
    first = pending[1]
    assert (first["mission_id"], first["robot"], first["pending"]) == ("m1", "idmind", True)
    assert (first["component"], first["code"], first["location"], first["shelf"]) == (
        "box_1",
        "box_1",
        "warehouse_1",
        12,
    )
    assert (first["parts_per_box"], first["quantity"], first["destination"]) == (10, 1, "workstation_1")
    assert first["failure_kind"] == "ObjectNotFound" and first["task"] == list(LOADING)
    assert first["options"] == list(OPTIONS) and "workstation_2" in first["destinations"]
    assert "dock" not in first["destinations"]  # nothing is put down at a docking station
    to_dock = running.client.post("/operator/requests/h1", json={"action": "change_destination", "destination": "dock"})
    assert to_dock.status_code == 422 and "docking station" in to_dock.text
    assert "box_1 missing" in first["message"] and first["order"]["order_id"] == "o1"
    answer = running.client.post("/operator/requests/h1", json={"action": "partial", "quantity": 3})
    assert answer.status_code == 200, answer.text
    assert [r["request_id"] for r in running.client.get("/operator/requests?state=pending").json()] == ["h2"]
    answered = running.client.get("/operator/requests", params={"state": "answered"}).json()
    assert [(r["request_id"], r["answered"], r["pending"]) for r in answered] == [("h1", True, False)]
    assert [r["request_id"] for r in running.client.get("/operator/requests?state=all").json()] == ["h2", "h1"]
    bad = running.client.get("/operator/requests", params={"state": "lost"})
    assert bad.status_code == 422 and bad.json()["detail"][0]["loc"] == ["query", "state"]


@pytest.mark.parametrize("running", API_ONLY, indirect=True)
def test_an_aborted_missions_reboot_request_stays_in_the_inbox_until_its_robot_is_back_in_service(running):
    from orchestrator.events import MissionAborted, RobotStatusChanged

    mission_id = running.client.post("/goals", json=dict(GOAL, mission_id="m1")).json()["mission_id"]
    with open_store(running.db_url) as store:
        store.append(f"mission-{mission_id}", [HelpRequested(mission_id, "h1", "ask", OPTIONS)], ANY_VERSION)
        aborted = HelpRequested(mission_id, "h2", "mission aborted: no feasible plan", ("reboot",))
        store.append(f"mission-{mission_id}", [aborted], ANY_VERSION)
        store.append("world", [RobotStatusChanged("idmind", "NonCandidateForMission", "no feasible plan")], ANY_VERSION)
        store.append(f"mission-{mission_id}", [MissionAborted(mission_id, "no feasible plan")], ANY_VERSION)
    pending = wait_for(lambda: (r := running.client.get("/operator/requests").json()) and r)
    assert [(r["request_id"], r["pending"], r["options"]) for r in pending] == [("h2", True, ["reboot"])]
    assert running.client.get("/operator/requests?state=answered").json() == []  # h1 is closed, not answered
    # an answer the request does not offer, to a mission that ended: the request is closed (409), not 422
    closed = running.client.post("/operator/requests/h1", json={"action": "partial", "quantity": 0})
    assert closed.status_code == 409 and "ended" in closed.json()["detail"]
    reboot = running.client.post("/operator/requests/h2", json={"action": "confirm"})
    assert reboot.status_code == 409 and "POST /robots/idmind/service" in reboot.json()["detail"]
    back = running.client.post("/robots/idmind/service", json={"in_service": True, "operator": "ana"})
    assert back.status_code in (200, 201), back.text
    wait_for(lambda: running.client.get("/operator/requests").json() == [])
    answered = running.client.get("/operator/requests?state=answered").json()
    assert [(r["request_id"], r["answered"]) for r in answered] == [("h2", True)]


def test_after_a_change_for_an_equivalent_task_the_mission_view_names_the_component_being_fetched(tmp_path):
    from orchestrator.runtime.cases import case_4_1, run_case
    from orchestrator.service.views import fold_mission

    with open_store(f"sqlite:///{tmp_path / 'log.db'}") as store:
        run_case(case_4_1("m41"), store)
        records = store.read_stream("mission-m41", decode=False)
    decided = next(r for r in records if r.event_type == "RecoveryDecided")
    assert decided.payload["strategy"] == "ChangeForEquivalentTask"
    chosen = decided.payload["details"]["equivalent"]["component"]
    view = fold_mission("m41", records)
    # the goal named box_1 (missing); recovery fetched `chosen` from workstation_2 instead, and delivered it
    assert chosen != "box_1" and [o["component"] for o in view.orders] == [chosen]
    assert view.state == "completed" and view.delivered == [view.orders[0]["order_id"]]
