"""The console's pages and the read-only routes screens need, on a real daemon: open pages, guarded data."""

from __future__ import annotations

from io import BytesIO

import httpx
import pytest
from PIL import Image

from tests.service.conftest import GOAL, wait_for

TOKEN = "console-token-0123456789"
GUARDED = [{"http.host": "127.0.0.1", "http.token": TOKEN, "workers.count": 0}]


@pytest.mark.parametrize("running", GUARDED, indirect=True)
def test_pages_load_without_the_token_and_every_data_route_needs_it(running):
    with httpx.Client(base_url=running.url) as anonymous:
        root = anonymous.get("/", follow_redirects=False)
        assert root.status_code == 307 and root.headers["location"] == "/console/"
        page = anonymous.get("/console/")
        assert (
            page.status_code == 200 and "amrorch" in page.text and page.headers["content-type"].startswith("text/html")
        )
        assert anonymous.get("/console/vendor/d3-hierarchy/d3-hierarchy.min.js").status_code == 200
        for path in ("/world/map", "/world/map.png", "/world/catalog", "/sparql/examples", "/operator/requests"):
            assert anonymous.get(path).status_code == 401, path
        assert anonymous.get("/console/../world/catalog").status_code == 401
    with httpx.Client(base_url=running.url, headers={"Authorization": f"Bearer {TOKEN}"}) as authed:
        assert authed.get("/world/catalog").status_code == 200


def test_map_frame_png_and_locations_are_the_scenarios_and_the_world_models(running):
    frame = running.client.get("/world/map").json()
    assert (frame["width"], frame["height"], frame["resolution"], frame["origin"]) == (328, 408, 0.05, [-2.2, -10.2])
    names = {loc["name"]: loc for loc in frame["locations"]}
    assert (names["warehouse_1"]["x"], names["warehouse_1"]["y"], names["warehouse_1"]["kind"]) == (
        8.0,
        6.0,
        "warehouse",
    )
    png = running.client.get("/world/map.png")
    assert png.headers["content-type"] == "image/png"
    assert Image.open(BytesIO(png.content)).size == (328, 408)


def test_catalog_lists_the_names_a_goal_may_use(running):
    catalog = running.client.get("/world/catalog").json()
    assert catalog["robots"] == ["idmind"] and "box" in catalog["component_types"]
    assert {"name": "workstation_1", "kind": "workstation"} in catalog["locations"]
    assert {"name": "box_1", "type": "box", "location": "warehouse_1"} in catalog["components"]
    # it follows the log: a box moved since (by a mission, an operator) is shown where it is now
    from orchestrator.events import InventoryChanged
    from orchestrator.store import ANY_VERSION, open_store

    with open_store(running.db_url) as store:
        moved = InventoryChanged("box_1", "box", "workstation_2", "warehouse_1")
        store.append("world", [moved], ANY_VERSION, sim_time=1.0)
    catalog = running.client.get("/world/catalog").json()
    assert {"name": "box_1", "type": "box", "location": "workstation_2"} in catalog["components"]


def test_query_examples_are_those_of_docs_queries(running):
    examples = {e["name"]: e for e in running.client.get("/sparql/examples").json()}
    assert "listing-1" in examples and examples["listing-1"]["title"].startswith("Listing 1 of the paper")
    assert "SELECT ?location" in examples["listing-1"]["query"]


def test_timeline_is_the_missions_audit_and_404_for_an_unknown_mission(running):
    mission_id = running.client.post("/goals", json=GOAL).json()["mission_id"]
    wait_for(lambda: running.client.get(f"/missions/{mission_id}").json()["state"] == "completed")
    timeline = running.client.get(f"/missions/{mission_id}/timeline").json()
    kinds = [e["kind"] for e in timeline["entries"]]
    assert kinds[0] == "GoalAccepted" and kinds[-1] == "MissionCompleted" and timeline["ticks"] > 0
    assert "PlanProduced" in kinds
    assert running.client.get("/missions/nope/timeline").status_code == 404
