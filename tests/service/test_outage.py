"""The API while PostgreSQL refuses every connection: 503 with Retry-After, never a 500, and back after.

The outage is real: the test database stops allowing connections and its backends are terminated,
so the server refuses every connection to it (the shared server itself stays up).
"""

from __future__ import annotations

import httpx
import sqlalchemy as sa

from tests.conftest import _pg_admin_url
from tests.service.conftest import GOAL, start_daemon, wait_for


def _refuse_connections(db_url: str, refuse: bool) -> None:
    name = sa.make_url(db_url).database
    engine = sa.create_engine(_pg_admin_url(), isolation_level="AUTOCOMMIT")
    with engine.connect() as conn:
        conn.execute(sa.text(f'ALTER DATABASE "{name}" ALLOW_CONNECTIONS {"false" if refuse else "true"}'))
        if refuse:
            conn.execute(
                sa.text("SELECT pg_terminate_backend(pid) FROM pg_stat_activity WHERE datname = :n"), {"n": name}
            )
    engine.dispose()


def test_goals_get_503_with_retry_after_while_the_database_is_away_and_201_after(pg_url, tmp_path):
    daemon, thread = start_daemon(pg_url, **{"workers.count": 0, "sparql.projection": str(tmp_path / "projection")})
    client = httpx.Client(base_url=f"http://127.0.0.1:{daemon.port}", timeout=60)
    try:
        assert client.post("/goals", json=GOAL, headers={"Idempotency-Key": "before"}).status_code == 201
        _refuse_connections(pg_url, True)
        try:
            during = client.post("/goals", json=GOAL, headers={"Idempotency-Key": "during"})
            assert during.status_code == 503, during.text
            assert int(during.headers["Retry-After"]) > 0
            assert "unavailable" in during.json()["detail"]
            assert client.get("/healthz").status_code == 503
        finally:
            _refuse_connections(pg_url, False)
        after = wait_for(
            lambda: (
                (r := client.post("/goals", json=GOAL, headers={"Idempotency-Key": "during"})).status_code == 201 and r
            ),
            timeout=60,
            interval=0.5,
        )
        # the read model rode the outage out: it shows the new mission (and the refused goal was not half-written)
        wanted = {after.json()["mission_id"]}

        def shown():
            missions = client.get("/missions").json()
            return wanted <= {m["mission_id"] for m in missions} and missions

        missions = wait_for(shown, timeout=60, interval=0.5)
        assert len(missions) == 2
    finally:
        daemon.shutdown()
        thread.join(30)
