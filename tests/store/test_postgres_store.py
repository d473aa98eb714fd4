"""The store contract on PostgreSQL (runs when AMRORCH_TEST_DATABASE_URL is set; CI sets it)."""

from __future__ import annotations

import threading

import pytest

from orchestrator.store import ANY_VERSION, NO_STREAM, open_store
from tests.store.contract import SqlStoreContract, ping


class TestPostgresStore(SqlStoreContract):
    @pytest.fixture(autouse=True)
    def _url(self, pg_url):
        self.url = pg_url

    def make_store(self):
        return open_store(self.url)


def test_payload_is_jsonb_queryable(pg_url):
    import sqlalchemy as sa

    with open_store(pg_url) as store:
        store.append("mission-a", [ping(3, robot="r2")], NO_STREAM)
        with store.engine.connect() as conn:
            robot = conn.execute(sa.text("SELECT payload->>'robot' FROM events")).scalar()
        assert robot == "r2"


def test_live_subscriber_is_woken_by_notify(pg_url):
    """With LISTEN/NOTIFY the subscriber gets a new event well before its idle timeout."""
    import time

    with open_store(pg_url) as store:
        stop = threading.Event()
        got: list[float] = []
        store.append("mission-a", [ping(0)], NO_STREAM)

        def later() -> None:
            time.sleep(0.5)
            got.append(time.monotonic())
            store.append("mission-a", [ping(1)], ANY_VERSION)

        threading.Thread(target=later).start()
        seen = []
        for recorded in store.subscribe(1, stop=stop, idle_timeout=30.0):
            seen.append(recorded.position)
            if len(seen) == 2:
                latency = time.monotonic() - got[0]
                stop.set()
        assert seen == [1, 2]
        assert latency < 5.0
