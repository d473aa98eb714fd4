"""Two daemons on one PostgreSQL log sharing a projection directory: one holds the projector role,
the other forwards /sparql to it, and takes the role over when the holder stops."""

from __future__ import annotations

import httpx
from SPARQLWrapper import JSON, SPARQLWrapper

from orchestrator.store import open_store
from orchestrator.store.leases import LeaseTable
from tests.service.conftest import start_daemon, wait_for

QUERY = "PREFIX amr: <https://w3id.org/amrorch/amr#> SELECT (COUNT(*) AS ?n) WHERE { ?s ?p ?o }"


def count(url: str) -> int:
    client = SPARQLWrapper(f"{url}/sparql")
    client.setQuery(QUERY)
    client.setReturnFormat(JSON)
    return int(client.query().convert()["results"]["bindings"][0]["n"]["value"])


def test_one_daemon_projects_the_other_forwards_and_takes_over_when_it_stops(pg_url, tmp_path):
    settings = {
        "workers.count": 0,
        "sparql.projection": str(tmp_path / "projection"),
        "workers.lease_ttl": 1.0,
        "workers.heartbeat": 0.2,
    }
    first, first_thread = start_daemon(pg_url, **settings)
    second, second_thread = start_daemon(pg_url, **settings)
    try:
        urls = [f"http://127.0.0.1:{d.port}" for d in (first, second)]
        holder = wait_for(lambda: next((d for d in (first, second) if d.sparql.holding), None))
        other = second if holder is first else first
        assert not other.sparql.holding
        answers = [count(url) for url in urls]
        assert answers[0] == answers[1] > 0, "both answer from the one projection"
        bad = httpx.get(f"http://127.0.0.1:{other.port}/sparql", params={"query": "SELECT WHERE {"})
        assert bad.status_code == 400, "the holder's syntax error comes back as a 400"
        holder.shutdown()
        (first_thread if holder is first else second_thread).join(30)
        wait_for(lambda: other.sparql.holding, timeout=10)
        assert count(f"http://127.0.0.1:{other.port}") == answers[0]
        with open_store(pg_url) as store:
            (lease,) = LeaseTable(store).leases("projector:")
        assert lease.holder == other.daemon_id and lease.epoch == 2
    finally:
        for daemon, thread in ((first, first_thread), (second, second_thread)):
            daemon.shutdown()
            thread.join(30)
