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
