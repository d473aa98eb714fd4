"""Dispatch and mission commands over HTTP against a real daemon: the fleet chooses, robots leave and return."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

from orchestrator.cli import app as cli
from orchestrator.store import open_store
from tests.service.conftest import GOAL, wait_for

API_ONLY = [{"workers.count": 0}]
FLEET_GOAL = {"orders": GOAL["orders"]}


def _events(running, mission_id: str) -> list[dict]:
    return running.client.get(f"/missions/{mission_id}/events").json()


def test_a_goal_without_a_robot_is_assigned_runs_and_replays(running):
    response = running.client.post("/goals", json=FLEET_GOAL)
    assert response.status_code == 201, response.text
    body = response.json()
    assert body["robot"] == "idmind"
    mission_id = body["mission_id"]
    view = wait_for(lambda: (v := running.client.get(f"/missions/{mission_id}").json())["state"] == "completed" and v)
    assert view["robot"] == "idmind" and view["delivered"] == ["o1"]
    types = [e["event_type"] for e in _events(running, mission_id)]
    assert types[:3] == ["PolicyConfigured", "GoalAccepted", "TaskAssigned"]
    assigned = _events(running, mission_id)[2]["payload"]
    assert assigned["robot"] == "idmind" and assigned["candidates"][0]["robot"] == "idmind"
    assert assigned["candidates"][0]["excluded"] == "" and assigned["candidates"][0]["travel"] > 0
    result = CliRunner().invoke(cli, ["replay", "--all", "--verify", "--db", running.db_url])
    assert result.exit_code == 0, result.output
    assert "dispatch: identical (1 decisions)" in result.output


def test_an_out_of_service_robot_gets_no_work_until_it_is_returned(running):
    out = running.client.post("/robots/idmind/service", json={"in_service": False, "reason": "wheel check"})
    assert out.status_code == 201, out.text
    again = running.client.post("/robots/idmind/service", json={"in_service": False})
    assert again.status_code == 409 and "out of service already" in again.json()["detail"]
    assert wait_for(lambda: running.client.get("/robots/idmind").json()["in_service"] is False)
    named = running.client.post("/goals", json=dict(GOAL, mission_id="named")).json()["mission_id"]
    waiting = running.client.post("/goals", json=dict(FLEET_GOAL, mission_id="fleet"))
    assert waiting.status_code == 201 and waiting.json()["robot"] == ""
    (assigned,) = [e for e in _events(running, "fleet") if e["event_type"] == "TaskAssigned"]
    assert assigned["payload"]["candidates"][0]["excluded"] == "out of service"
    t0 = running.client.get("/world").json()["sim_time"] or 0.0
    wait_for(lambda: (running.client.get("/world").json()["sim_time"] or 0.0) > t0 + 2.0)  # the world goes on
    assert [e["event_type"] for e in _events(running, named)] == ["PolicyConfigured", "GoalAccepted"]
    back = running.client.post("/robots/idmind/service", json={"in_service": True})
    assert back.status_code == 201
    done = wait_for(lambda: (v := running.client.get("/missions/fleet").json())["state"] == "completed" and v)
    assert done["robot"] == "idmind"
    moved = [e for e in _events(running, "fleet") if e["event_type"] == "TaskReassigned"]
    assert [(m["payload"]["previous_robot"], m["payload"]["robot"], m["payload"]["reason"]) for m in moved] == [
        ("", "idmind", "unassigned")
    ]
    assert wait_for(lambda: running.client.get(f"/missions/{named}").json()["state"] == "completed")
    result = CliRunner().invoke(cli, ["replay", "--all", "--verify", "--db", running.db_url])
    assert result.exit_code == 0, result.output


@pytest.mark.parametrize("running", API_ONLY, indirect=True)
def test_service_changes_are_checked_and_idempotent(running):
    assert running.client.post("/robots/nobody/service", json={"in_service": False}).status_code == 404
    assert running.client.post("/robots/idmind/service", json={"in_service": "no"}).status_code == 422
    assert running.client.post("/robots/idmind/service", json={"in_service": True}).status_code == 409
    key = {"Idempotency-Key": "svc-1"}
    first = running.client.post("/robots/idmind/service", json={"in_service": False}, headers=key)
    again = running.client.post("/robots/idmind/service", json={"in_service": False}, headers=key)
    assert (first.status_code, again.status_code) == (201, 200)
    assert first.json()["position"] == again.json()["position"]


@pytest.mark.parametrize("running", API_ONLY, indirect=True)
def test_an_order_is_added_once_to_an_open_mission_and_refused_once_it_ended(running):
    mission_id = running.client.post("/goals", json=dict(GOAL, mission_id="m1")).json()["mission_id"]
    order = {"order_id": "o2", "component_type": "box", "destination": "workstation_2"}
    assert running.client.post("/missions/nope/orders", json=order).status_code == 404
    bad = running.client.post(f"/missions/{mission_id}/orders", json=dict(order, destination="mars"))
    assert bad.status_code == 422 and bad.json()["detail"][0]["loc"] == ["body", "destination"]
    key = {"Idempotency-Key": "add-o2"}
    first = running.client.post(f"/missions/{mission_id}/orders", json=order, headers=key)
    again = running.client.post(f"/missions/{mission_id}/orders", json=order, headers=key)
    assert (first.status_code, again.status_code) == (201, 200), first.text
    assert first.json()["position"] == again.json()["position"]
    twice = running.client.post(f"/missions/{mission_id}/orders", json=order)
    assert twice.status_code == 409 and "has an order 'o2' already" in twice.json()["detail"]
    box_1 = dict(order, order_id="o3", component="box_1")  # the goal's order o1 brings box_1 already
    same_box = running.client.post(f"/missions/{mission_id}/orders", json=box_1)
    assert same_box.status_code == 409 and "(order 'o1')" in same_box.json()["detail"]
    view = running.client.get(f"/missions/{mission_id}").json()
    assert [o["order_id"] for o in view["orders"]] == ["o1", "o2"]
    from orchestrator.events import MissionAborted
    from orchestrator.store import ANY_VERSION

    with open_store(running.db_url) as store:
        store.append(f"mission-{mission_id}", [MissionAborted(mission_id, "test")], ANY_VERSION)
    late = running.client.post(f"/missions/{mission_id}/orders", json=dict(order, order_id="o3"))
    assert late.status_code == 409 and "has ended" in late.json()["detail"]


def test_a_cancelled_mission_halts_goes_back_to_its_dock_and_ends_cancelled(running):
    mission_id = running.client.post("/goals", json=dict(GOAL, mission_id="c1")).json()["mission_id"]
    wait_for(lambda: any(e["event_type"] == "ActionStarted" for e in _events(running, mission_id)))
    first = running.client.post(f"/missions/{mission_id}/cancel", json={"reason": "line stopped"})
    assert first.status_code == 201, first.text
    again = running.client.post(f"/missions/{mission_id}/cancel", json={})
    assert again.status_code == 409 and "cancelled already" in again.json()["detail"]
    view = wait_for(lambda: (v := running.client.get(f"/missions/{mission_id}").json())["state"] == "cancelled" and v)
    assert view["reason"] == "cancelled by operator: line stopped" and view["delivered"] == []
    events = _events(running, mission_id)
    types = [e["event_type"] for e in events]
    at = types.index("CancellationRequested")
    assert "PlanProduced" in types[at:] and types[-2:] == ["MissionCancelled", "TreeTicked"]
    way_back = [e for e in events[at:] if e["event_type"] == "PlanProduced"][-1]["payload"]["actions"]
    assert way_back[-1][0] == "dock" and not any(a[0] == "wait_until_loading" for a in way_back)
    docked = wait_for(lambda: (r := running.client.get("/robots/idmind").json())["docked"] is True and r)
    assert docked["waiting_for"] is None  # docked, nobody in its way
    late = running.client.post(f"/missions/{mission_id}/cancel", json={})
    assert late.status_code == 409 and "has ended" in late.json()["detail"]
    result = CliRunner().invoke(cli, ["replay", "--all", "--verify", "--db", running.db_url])
    assert result.exit_code == 0, result.output


@pytest.mark.parametrize("running", API_ONLY, indirect=True)
def test_patch_changes_priority_and_deadline_and_refuses_what_changes_nothing(running):
    mission_id = running.client.post("/goals", json=dict(GOAL, mission_id="p1")).json()["mission_id"]
    assert running.client.patch("/missions/nope", json={"priority": "HighPriority"}).status_code == 404
    empty = running.client.patch(f"/missions/{mission_id}", json={})
    assert empty.status_code == 422 and "priority or a deadline" in empty.json()["detail"][0]["msg"]
    assert running.client.patch(f"/missions/{mission_id}", json={"priority": "Urgent"}).status_code == 422
    assert running.client.patch(f"/missions/{mission_id}", json={"deadline": -1}).status_code == 422
    done = running.client.patch(f"/missions/{mission_id}", json={"priority": "HighPriority", "deadline": 120})
    assert done.status_code == 201 and done.json()["event_type"] == "MissionUpdated"
    view = running.client.get(f"/missions/{mission_id}").json()
    assert view["orders"][0]["priority"] == "HighPriority" and view["deadline"] == 120.0
    assert running.client.post(f"/missions/{mission_id}/cancel", json={}).status_code == 201
    refused = running.client.patch(f"/missions/{mission_id}", json={"deadline": 60})
    assert refused.status_code == 409 and "is cancelled" in refused.json()["detail"]


@pytest.mark.parametrize("running", API_ONLY, indirect=True)
def test_the_catalogue_follows_the_log_a_component_added_later_may_be_ordered(running):
    goal = {"robot": "idmind", "orders": [dict(GOAL["orders"][0], component="box_new")]}
    before = running.client.post("/goals", json=goal)
    assert before.status_code == 422 and "unknown component 'box_new'" in before.text
    from orchestrator.events import InventoryChanged
    from orchestrator.store import ANY_VERSION

    with open_store(running.db_url) as store:
        store.append("world", [InventoryChanged("box_new", "box", "warehouse_2")], ANY_VERSION)
    after = running.client.post("/goals", json=goal)
    assert after.status_code == 201, after.text


PLAN = """; box_1 to workstation_1, by hand
(undock idmind)
(move_base dock warehouse_1 idmind)
(wait_until_loading warehouse_1 box_1 idmind)
(move_base warehouse_1 workstation_1 idmind)
(wait_until_unload workstation_1 box_1 idmind)
(dock idmind)
"""


@pytest.mark.parametrize("running", API_ONLY, indirect=True)
def test_a_written_plan_is_refused_with_its_failing_step_or_recorded(running):
    mission_id = running.client.post("/goals", json=dict(GOAL, mission_id="w1")).json()["mission_id"]
    assert running.client.post("/missions/nope/plan", json={"plan": PLAN}).status_code == 404
    bad = running.client.post(f"/missions/{mission_id}/plan", json={"plan": PLAN.replace("(undock idmind)\n", "")})
    assert bad.status_code == 422
    assert bad.json()["detail"][0]["msg"] == "step 1 (move_base dock warehouse_1 idmind): precondition does not hold"
    key = {"Idempotency-Key": "plan-1"}
    first = running.client.post(f"/missions/{mission_id}/plan", json={"plan": PLAN, "author": "ana"}, headers=key)
    again = running.client.post(f"/missions/{mission_id}/plan", json={"plan": PLAN, "author": "ana"}, headers=key)
    assert (first.status_code, again.status_code) == (201, 200), first.text
    (submitted,) = [e for e in _events(running, mission_id) if e["event_type"] == "PlanSubmitted"]
    assert submitted["payload"]["actions"][0] == ["undock", "idmind"] and submitted["payload"]["author"] == "ana"
    assert running.client.post(f"/missions/{mission_id}/cancel", json={}).status_code == 201
    late = running.client.post(f"/missions/{mission_id}/plan", json={"plan": PLAN})
    assert late.status_code == 409
