"""/sparql on the daemon: the knowledge endpoint mounted in the API, answering over the live log."""

from __future__ import annotations

import pytest
from SPARQLWrapper import JSON, SPARQLWrapper

from tests.service.conftest import GOAL


@pytest.mark.slow
@pytest.mark.parametrize("running", [{"workers.count": 0}], indirect=True)
def test_sparql_endpoint_answers_over_the_daemon_log(running):
    running.client.post("/goals", json=dict(GOAL, mission_id="q1"))
    client = SPARQLWrapper(f"{running.url}/sparql")
    client.setReturnFormat(JSON)
    client.setQuery("SELECT (COUNT(*) AS ?n) WHERE { GRAPH ?g { ?s ?p ?o } }")
    rows = client.queryAndConvert()["results"]["bindings"]
    assert int(rows[0]["n"]["value"]) > 0
    bad = running.client.get("/sparql", params={"query": "SELECT WHERE {"})
    assert bad.status_code == 400
    post = running.client.post(
        "/sparql", content="SELECT ?s WHERE { ?s ?p ?o } LIMIT 1", headers={"content-type": "application/sparql-query"}
    )
    assert post.status_code == 200 and "results" in post.json()


#: A four-way cross product of the whole projection: runs far longer than any test waits.
SLOW = "SELECT (COUNT(*) AS ?n) WHERE { ?a ?b ?c . ?d ?e ?f . ?g ?h ?i . ?j ?k ?l }"


@pytest.mark.slow
def test_slow_queries_wait_on_their_own_threads_healthz_answers_and_shutdown_does_not_wait(tmp_path):
    import threading
    import time

    import httpx

    from tests.service.conftest import start_daemon

    daemon, thread = start_daemon(
        f"sqlite:///{tmp_path / 'log.db'}",
        **{"workers.count": 0, "sparql.timeout": 60.0, "sparql.concurrency": 2, "sparql.queue": 48},
    )
    url = f"http://127.0.0.1:{daemon.port}"
    statuses: list[int] = []
    with httpx.Client(base_url=url, timeout=120) as client:
        assert client.get("/sparql", params={"query": "ASK {}"}).status_code == 200  # the child is up
        askers = [
            threading.Thread(target=lambda: statuses.append(client.get("/sparql", params={"query": SLOW}).status_code))
            for _ in range(50)
        ]
        for asker in askers:
            asker.start()
        deadline = time.monotonic() + 30
        while daemon.sparql.worker.in_flight < 50 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert daemon.sparql.worker.in_flight == 50
        latencies = []
        for _ in range(20):
            started = time.monotonic()
            assert client.get("/healthz").status_code == 200
            assert client.get("/missions").status_code == 200
            latencies.append(time.monotonic() - started)
        assert max(latencies) < 0.5, latencies
        full = client.get("/sparql", params={"query": "ASK {}"})
        assert full.status_code == 503 and full.headers["retry-after"] == "60"
        started = time.monotonic()
        daemon.shutdown()
        thread.join(60)
        stopped_in = time.monotonic() - started
        for asker in askers:
            asker.join(30)
    assert not thread.is_alive() and stopped_in < 10, stopped_in
    assert statuses == [503] * 50
