"""The SPARQL 1.1 Protocol endpoint: `amrorch sparql serve` on loopback, queried with SPARQLWrapper."""

from __future__ import annotations

import subprocess
import time
import urllib.error
import urllib.parse
import urllib.request

import pytest
from SPARQLWrapper import CSV, JSON, POST, TSV, SPARQLWrapper
from SPARQLWrapper.SPARQLExceptions import QueryBadFormed

from orchestrator.knowledge.bootstrap import ensure_world_loaded
from orchestrator.store import open_store
from tests.knowledge.histories import append_case_41
from tests.knowledge.sparql_server import case_41_log, free_port, serve_command, sparql_server

LISTING_1 = """PREFIX rdf: <http://www.w3.org/1999/02/22-rdf-syntax-ns#>
PREFIX on: <http://www.semanticweb.org/idmind#>
SELECT ?location (COUNT(?component) as ?count)
WHERE { ?component rdf:type on:box . ?component on:hasLocation ?location . }
GROUP BY ?location"""
LISTING_2 = """PREFIX rdf: <http://www.w3.org/1999/02/22-rdf-syntax-ns#>
PREFIX on: <http://www.semanticweb.org/idmind#>
SELECT ?component ?usage
WHERE { ?component rdf:type on:workstation . ?component on:MinimumNumberComponets ?usage . }"""
TABLE_3 = {"workstation_3": (10, 5), "workstation_2": (15, 10), "workstation_1": (5, 20)}
#: Four-way cross product of the whole store: far longer than the endpoint's time limit.
SLOW = "SELECT (COUNT(*) AS ?n) WHERE { ?a ?b ?c . ?d ?e ?f . ?g ?h ?i . ?j ?k ?l }"


@pytest.fixture(scope="module")
def endpoint(tmp_path_factory):
    url = case_41_log(tmp_path_factory.mktemp("endpoint"))
    with sparql_server(url, "--timeout", "2") as base:
        yield base, url


def _client(base: str, query: str, fmt=JSON, method=None) -> SPARQLWrapper:
    client = SPARQLWrapper(base)
    client.setQuery(query)
    client.setReturnFormat(fmt)
    if method:
        client.setMethod(method)
    return client


def _local(iri: str) -> str:
    return iri.rsplit("#", 1)[-1]


def test_listings_1_and_2_over_the_endpoint_answer_table_3(endpoint) -> None:
    base, _ = endpoint
    counts = _client(base, LISTING_1).queryAndConvert()["results"]["bindings"]
    minima = _client(base, LISTING_2, method=POST).queryAndConvert()["results"]["bindings"]
    count = {_local(b["location"]["value"]): int(b["count"]["value"]) for b in counts}
    usage = {_local(b["component"]["value"]): int(b["usage"]["value"]) for b in minima}
    assert {k: (count[k], usage[k]) for k in count} == TABLE_3 and usage.keys() == count.keys()


def test_csv_and_tsv_results(endpoint) -> None:
    base, _ = endpoint
    csv = _client(base, LISTING_2 + " ORDER BY ?component", CSV).queryAndConvert().decode()
    assert csv.splitlines() == [
        "component,usage",
        *(f"http://www.semanticweb.org/idmind#workstation_{i},{u}" for i, u in ((1, 20), (2, 10), (3, 5))),
    ]
    tsv = _client(base, "SELECT ?n WHERE { BIND(7 AS ?n) }", TSV).queryAndConvert().decode()
    assert tsv.splitlines() == ["?n", "7"]


def test_history_query_over_the_endpoint_sees_failures_by_kind_and_robot(endpoint) -> None:
    base, _ = endpoint
    query = """SELECT ?robot ?kind (COUNT(?f) AS ?n) WHERE {
      ?f a fro:TaskFailure, ?kind ; amr:ofMission/amr:robot ?robot . FILTER(?kind != fro:TaskFailure)
    } GROUP BY ?robot ?kind ORDER BY ?kind"""
    rows = _client(base, query).queryAndConvert()["results"]["bindings"]
    assert [(_local(r["robot"]["value"]), _local(r["kind"]["value"]), r["n"]["value"]) for r in rows] == [
        ("idmind", "InaccurateInventory", "1"),
        ("idmind", "ObjectNotFound", "1"),
    ]


def test_endpoint_catches_up_with_new_events(endpoint) -> None:
    base, url = endpoint
    with open_store(url) as store:
        append_case_41(store, "m9", t0=100.0)
    rows = _client(base, "SELECT ?m WHERE { ?m a amr:Mission } ORDER BY ?m").queryAndConvert()["results"]["bindings"]
    assert [r["m"]["value"].rsplit("/", 1)[1] for r in rows] == ["m1", "m9"]


def test_post_with_sparql_query_body_and_format_parameter(endpoint) -> None:
    base, _ = endpoint
    request = urllib.request.Request(
        base + "?format=csv",
        data=LISTING_2.encode(),
        method="POST",
        headers={"Content-Type": "application/sparql-query"},
    )
    with urllib.request.urlopen(request, timeout=30) as response:
        assert response.headers["Content-Type"].startswith("text/csv")
        assert response.read().decode().splitlines()[0] == "component,usage"


def test_malformed_query_is_400_with_the_parser_position(endpoint) -> None:
    base, _ = endpoint
    with pytest.raises(QueryBadFormed, match=r"error at 1:\d+"):
        _client(base, "SELECT ?x WHERE { ?x ?p }").queryAndConvert()


def _status(base: str, **kwargs) -> tuple[int, str]:
    try:
        with urllib.request.urlopen(urllib.request.Request(base, **kwargs), timeout=60) as response:
            return response.status, response.read().decode()
    except urllib.error.HTTPError as error:
        return error.code, error.read().decode()


def test_updates_are_403_in_every_form(endpoint) -> None:
    base, _ = endpoint
    update = "INSERT DATA { <a:b> <a:c> <a:d> }"
    with pytest.raises(urllib.error.HTTPError) as info:
        _client(base, update, method=POST).queryAndConvert()
    assert info.value.code == 403
    assert _status(base + "?" + urllib.parse.urlencode({"query": update}))[0] == 403
    assert (
        _status(
            base,
            data=urllib.parse.urlencode({"update": update}).encode(),
            method="POST",
            headers={"Content-Type": "application/x-www-form-urlencoded"},
        )[0]
        == 403
    )
    assert (
        _status(base, data=update.encode(), method="POST", headers={"Content-Type": "application/sparql-update"})[0]
        == 403
    )
    assert _client(base, "ASK { ?s <a:c> <a:d> }").queryAndConvert()["boolean"] is False
    service = "SELECT * WHERE { SERVICE <http://127.0.0.1:9/sparql> { ?s ?p ?o } }"
    code, body = _status(base + "?" + urllib.parse.urlencode({"query": service}))
    assert code == 403 and "SERVICE" in body


@pytest.mark.slow
def test_a_query_over_the_time_limit_is_503_and_the_endpoint_keeps_serving(endpoint) -> None:
    base, _ = endpoint
    started = time.monotonic()
    with pytest.raises(urllib.error.HTTPError) as info:
        _client(base, SLOW).queryAndConvert()
    assert info.value.code == 503 and "cancelled" in info.value.read().decode()
    assert time.monotonic() - started < 30
    rows = _client(base, LISTING_1).queryAndConvert()["results"]["bindings"]
    assert len(rows) == 3


def test_bad_requests_name_the_problem(endpoint) -> None:
    base, _ = endpoint
    assert _status(base) == (400, "missing `query` parameter\n")
    code, body = _status(base + "?query=ASK%7B%7D", headers={"Accept": "image/png"})
    assert code == 406 and "available as application/sparql-results+json" in body


def test_the_route_mounts_in_a_fastapi_app_served_by_uvicorn(tmp_path) -> None:
    import threading

    import uvicorn
    from fastapi import FastAPI

    from orchestrator.knowledge.endpoint import sparql_route
    from orchestrator.knowledge.projection import projection_path
    from orchestrator.knowledge.query_worker import QueryWorker

    url = f"sqlite:///{tmp_path / 'host.db'}"
    with open_store(url) as store:
        ensure_world_loaded(store)
    worker = QueryWorker(url, projection_path(url), timeout=30)
    host = FastAPI()
    host.router.routes.append(sparql_route(worker))
    port = free_port()
    server = uvicorn.Server(uvicorn.Config(host, host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    try:
        deadline = time.monotonic() + 30
        while not server.started and time.monotonic() < deadline:
            time.sleep(0.05)
        rows = _client(f"http://127.0.0.1:{port}/sparql", LISTING_2).queryAndConvert()["results"]["bindings"]
        assert len(rows) == 3
    finally:
        server.should_exit = True
        thread.join(10)
        worker.close()


def test_xml_results_and_accept_header_negotiation(endpoint) -> None:
    from SPARQLWrapper import XML

    base, _ = endpoint
    document = _client(base, LISTING_2, XML).queryAndConvert()
    assert len(document.getElementsByTagName("result")) == 3
    request = urllib.request.Request(
        base + "?" + urllib.parse.urlencode({"query": LISTING_2}),
        headers={"Accept": "text/tab-separated-values, application/json;q=0.5"},
    )
    with urllib.request.urlopen(request, timeout=30) as response:
        assert response.headers["Content-Type"].startswith("text/tab-separated-values")
        assert response.read().decode().splitlines()[0] == "?component\t?usage"


def test_serve_reports_a_projection_held_elsewhere_in_one_line(endpoint) -> None:
    _, url = endpoint
    result = subprocess.run(serve_command(url, free_port()), capture_output=True, text=True, timeout=120)
    assert result.returncode == 1
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(
        "amrorch: error: SPARQL query worker could not start: cannot open the SPARQL projection"
    )
