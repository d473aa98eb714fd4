"""The daemon on PostgreSQL (runs where AMRORCH_TEST_DATABASE_URL is set, as in CI)."""

from __future__ import annotations

import httpx

from tests.service.conftest import GOAL, start_daemon, wait_for


def test_goal_to_completed_mission_on_postgresql(pg_url, tmp_path):
    daemon, thread = start_daemon(pg_url, **{"sparql.projection": str(tmp_path / "projection")})
    try:
        client = httpx.Client(base_url=f"http://127.0.0.1:{daemon.port}", timeout=10)
        first = client.post("/goals", json=GOAL, headers={"Idempotency-Key": "pg-1"})
        again = client.post("/goals", json=GOAL, headers={"Idempotency-Key": "pg-1"})
        assert (first.status_code, again.status_code) == (201, 200)
        mission_id = first.json()["mission_id"]
        assert again.json()["mission_id"] == mission_id
        view = wait_for(lambda: (v := client.get(f"/missions/{mission_id}").json())["state"] == "completed" and v)
        assert view["delivered"] == ["o1"]
    finally:
        daemon.shutdown()
        thread.join(30)
