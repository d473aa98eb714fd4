"""The SPARQL 1.1 Protocol with clients nobody here wrote: SPARQLWrapper and rdflib's SPARQLStore in every format.

One `amrorch sparql serve` with a bearer token and a CORS allow-list answers all of them;
the dataset parameters, CORS preflight and the token rule are checked on the same server.
"""

from __future__ import annotations

import json
import os
import subprocess
import threading
import time

import httpx
import pytest
import rdflib
from rdflib.plugins.stores.sparqlstore import SPARQLStore
from SPARQLWrapper import CSV, JSON, JSONLD, N3, POST, RDFXML, TSV, TURTLE, XML, SPARQLWrapper

from orchestrator.knowledge.projection import WORLD_GRAPH
from orchestrator.knowledge.world import WorldModel
from tests.knowledge.sparql_server import case_41_log, free_port, serve_command, sparql_server

TOKEN = "protocol-test-token-0123456789"
ORIGIN = "https://yasgui.example"
ON = "http://www.semanticweb.org/idmind#"
WORLD = WORLD_GRAPH.value
BOX_1 = rdflib.URIRef(ON + "box_1")
CONSTRUCT = "CONSTRUCT { ?c a on:box } WHERE { ?c a on:box }"
DESCRIBE = "DESCRIBE on:box_1"
#: Boxes the lab world holds.
BOXES = len(WorldModel.lab().components("box"))


@pytest.fixture(scope="module")
def endpoint(tmp_path_factory):
    url = case_41_log(tmp_path_factory.mktemp("protocol"))
    with sparql_server(url, "--token", TOKEN, "--cors-origin", ORIGIN, "--timeout", "20", token=TOKEN) as base:
        yield base


def _wrapper(base: str, query: str, fmt: str, method: str | None = None) -> SPARQLWrapper:
    client = SPARQLWrapper(base)
    client.addCustomHttpHeader("Authorization", f"Bearer {TOKEN}")
    client.setQuery(query)
    client.setReturnFormat(fmt)
    if method:
        client.setMethod(method)
    return client


def _boxes(graph: rdflib.Graph) -> set[str]:
    return {str(s) for s in graph.subjects(rdflib.RDF.type, rdflib.URIRef(ON + "box"))}


@pytest.mark.parametrize("fmt", [TURTLE, N3, RDFXML, XML, JSONLD])
@pytest.mark.parametrize("method", ["GET", POST])
def test_sparqlwrapper_construct_in_every_rdf_format(endpoint, fmt, method):
    result = _wrapper(endpoint, CONSTRUCT, fmt, method).query()
    graph = result.convert()
    if isinstance(graph, bytes):  # SPARQLWrapper hands Turtle and N3 over unparsed
        graph = rdflib.Graph().parse(data=graph, format="n3")
    boxes = _boxes(graph)
    assert len(boxes) == BOXES and str(BOX_1) in boxes
    expected = {TURTLE: "text/turtle", N3: "text/n3", RDFXML: "application/rdf+xml", XML: "application/rdf+xml"}
    assert result.info()["content-type"].startswith(expected.get(fmt, "application/ld+json"))


@pytest.mark.parametrize("fmt", [TURTLE, RDFXML, JSONLD])
def test_sparqlwrapper_describe(endpoint, fmt):
    graph = _wrapper(endpoint, DESCRIBE, fmt).queryAndConvert()
    if isinstance(graph, bytes):
        graph = rdflib.Graph().parse(data=graph, format="turtle")
    assert (BOX_1, rdflib.RDF.type, rdflib.URIRef(ON + "box")) in graph


@pytest.mark.parametrize("fmt", [JSON, XML, CSV, TSV])
@pytest.mark.parametrize("method", ["GET", POST])
def test_sparqlwrapper_select_and_ask_in_every_results_format(endpoint, fmt, method):
    count = _wrapper(endpoint, "SELECT (COUNT(?c) AS ?n) WHERE { ?c a on:box }", fmt, method).queryAndConvert()
    ask = _wrapper(endpoint, "ASK { on:box_1 a on:box }", fmt, method).queryAndConvert()
    if fmt == JSON:
        assert count["results"]["bindings"][0]["n"]["value"] == str(BOXES) and ask["boolean"] is True
    elif fmt == XML:
        assert count.getElementsByTagName("literal")[0].firstChild.data == str(BOXES)
        assert ask.getElementsByTagName("boolean")[0].firstChild.data == "true"
    else:
        assert count.decode().split()[-1] == str(BOXES) and ask.decode().strip() == "true"


def _store(base: str, fmt: str, method: str = "GET") -> SPARQLStore:
    return SPARQLStore(base, returnFormat=fmt, method=method, headers={"Authorization": f"Bearer {TOKEN}"})


@pytest.mark.parametrize("fmt", ["xml", "json", "csv", "tsv"])
@pytest.mark.parametrize("method", ["GET", "POST", "POST_FORM"])
def test_rdflib_sparqlstore_select_in_every_results_format(endpoint, fmt, method):
    graph = rdflib.Graph(_store(endpoint, fmt, method))
    rows = list(graph.query("SELECT ?c WHERE { ?c a <http://www.semanticweb.org/idmind#box> } ORDER BY ?c"))
    assert len(rows) == BOXES and str(rows[0][0]) == str(BOX_1)
    if fmt in ("xml", "json"):  # the CSV/TSV results format defines no ASK answer; rdflib reads none
        (ask,) = graph.query("ASK { <http://www.semanticweb.org/idmind#box_1> a ?t }")
        assert ask is True


@pytest.mark.parametrize("fmt", ["turtle", "nt", "xml", "json-ld", "application/rdf+xml", "n3"])
def test_rdflib_sparqlstore_construct_in_every_rdf_format(endpoint, fmt):
    graph = rdflib.Graph(_store(endpoint, fmt))
    result = graph.query(f"PREFIX on: <{ON}> {CONSTRUCT}")
    assert len(_boxes(result.graph)) == BOXES


def test_rdflib_sparqlstore_reads_a_named_graph_through_default_graph_uri(endpoint):
    world = rdflib.Graph(_store(endpoint, "json"), identifier=rdflib.URIRef(WORLD))
    assert (BOX_1, rdflib.RDF.type, rdflib.URIRef(ON + "box")) in world
    # The world graph holds the world only: no history (every hist: subject is history).
    subjects = {str(s) for s, _, _ in world.triples((None, rdflib.RDF.type, None))}
    assert subjects and not any(s.startswith("https://w3id.org/amrorch/history/") for s in subjects)


def _get(base: str, **params) -> httpx.Response:
    headers = {"Authorization": f"Bearer {TOKEN}", **params.pop("headers", {})}
    return httpx.get(base, params=params, headers=headers, timeout=30)


def _count(response: httpx.Response) -> int:
    assert response.status_code == 200, response.text
    return int(response.json()["results"]["bindings"][0]["n"]["value"])


def test_dataset_parameters_are_applied_never_ignored(endpoint):
    everything = _count(_get(endpoint, query="SELECT (COUNT(*) AS ?n) WHERE { ?s ?p ?o }"))
    world = _count(_get(endpoint, query="SELECT (COUNT(*) AS ?n) WHERE { ?s ?p ?o }", **{"default-graph-uri": WORLD}))
    in_world = _count(_get(endpoint, query=f"SELECT (COUNT(*) AS ?n) WHERE {{ GRAPH <{WORLD}> {{ ?s ?p ?o }} }}"))
    assert 0 < world == in_world < everything
    # Named graphs: only those named are visible to GRAPH ?g, and the default graph is then empty.
    graphs = "SELECT (COUNT(DISTINCT ?g) AS ?n) WHERE { GRAPH ?g { ?s ?p ?o } }"
    assert _count(_get(endpoint, query=graphs)) >= 2
    assert _count(_get(endpoint, query=graphs, **{"named-graph-uri": WORLD})) == 1
    assert _count(_get(endpoint, query="SELECT (COUNT(*) AS ?n) WHERE { ?s ?p ?o }", **{"named-graph-uri": WORLD})) == 0
    # The protocol's dataset replaces the query's FROM.
    from_world = f"SELECT (COUNT(*) AS ?n) FROM <{WORLD}> WHERE {{ ?s ?p ?o }}"
    assert _count(_get(endpoint, query=from_world)) == world
    assert _count(_get(endpoint, query=from_world, **{"named-graph-uri": WORLD})) == 0
    # SPARQLWrapper's own dataset calls send the same parameters.
    client = _wrapper(endpoint, "SELECT (COUNT(*) AS ?n) WHERE { ?s ?p ?o }", JSON)
    client.addDefaultGraph(WORLD)
    assert int(client.queryAndConvert()["results"]["bindings"][0]["n"]["value"]) == world


def test_a_graph_the_store_does_not_hold_is_400_naming_it(endpoint):
    unknown = _get(endpoint, query="ASK {}", **{"default-graph-uri": "http://example.org/elsewhere"})
    assert unknown.status_code == 400 and "<http://example.org/elsewhere>" in unknown.text and WORLD in unknown.text
    assert _get(endpoint, query="ASK {}", **{"named-graph-uri": "not an iri"}).status_code == 400


def test_accept_q_values_choose_the_format(endpoint):
    construct = f"PREFIX on: <{ON}> {CONSTRUCT}"
    cases = [
        (construct, "application/rdf+xml;q=0.5, application/n-triples;q=0.9", "application/n-triples"),
        (construct, "text/*", "text/turtle"),
        (construct, "application/json", "application/ld+json"),
        (construct, "*/*", "text/turtle"),
        ("ASK {}", "text/csv;q=0.2, application/sparql-results+xml;q=0.8", "application/sparql-results+xml"),
        ("ASK {}", "application/*", "application/sparql-results+json"),
        ("ASK {}", "", "application/sparql-results+json"),
    ]
    for query, accept, media in cases:
        response = _get(endpoint, query=query, headers={"Accept": accept})
        assert response.status_code == 200 and response.headers["content-type"].startswith(media), (accept, media)
    assert _get(endpoint, query=construct, headers={"Accept": "text/csv"}).status_code == 406
    assert _get(endpoint, query="ASK {}", headers={"Accept": "text/turtle"}).status_code == 406
    assert _get(endpoint, query="ASK {}", format="turtle").status_code == 406
    assert _get(endpoint, query="ASK {}", headers={"Accept": "not a media type"}).status_code == 400


def test_undecodable_text_is_400_and_other_bodies_are_415(endpoint):
    headers = {"Authorization": f"Bearer {TOKEN}"}
    raw = httpx.get(f"{endpoint}?query=ASK%7B%7D%FF", headers=headers, timeout=30)
    assert raw.status_code == 400 and "UTF-8" in raw.text
    body = httpx.post(
        endpoint, content=b"ASK {} \xff", headers={**headers, "Content-Type": "application/sparql-query"}, timeout=30
    )
    assert body.status_code == 400
    other = httpx.post(endpoint, json={"query": "ASK {}"}, headers=headers, timeout=30)
    assert other.status_code == 415
    big = httpx.post(
        endpoint,
        content=b"ASK {} #" + b"x" * (2 << 20),
        headers={**headers, "Content-Type": "application/sparql-query"},
        timeout=30,
    )
    assert big.status_code == 413


def test_the_token_is_needed_and_cors_preflight_needs_none(endpoint):
    assert httpx.get(endpoint, params={"query": "ASK {}"}, timeout=30).status_code == 401
    preflight = httpx.options(
        endpoint,
        headers={
            "Origin": ORIGIN,
            "Access-Control-Request-Method": "POST",
            "Access-Control-Request-Headers": "authorization, content-type",
        },
        timeout=30,
    )
    assert preflight.status_code == 200
    assert preflight.headers["access-control-allow-origin"] == ORIGIN
    assert "authorization" in preflight.headers["access-control-allow-headers"].lower()
    assert "POST" in preflight.headers["access-control-allow-methods"]
    # The browser's real request, as YASGUI sends it: a form POST with the token.
    answer = httpx.post(
        endpoint,
        data={"query": "ASK { on:box_1 a on:box }"},
        headers={
            "Origin": ORIGIN,
            "Authorization": f"Bearer {TOKEN}",
            "Accept": "application/sparql-results+json,*/*;q=0.9",
        },
        timeout=30,
    )
    assert answer.status_code == 200 and answer.json()["boolean"] is True
    assert answer.headers["access-control-allow-origin"] == ORIGIN
    refused = httpx.options(
        endpoint, headers={"Origin": "https://elsewhere.example", "Access-Control-Request-Method": "GET"}, timeout=30
    )
    assert refused.status_code == 400 and "access-control-allow-origin" not in refused.headers


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (["--host", "0.0.0.0"], "--host '0.0.0.0' is not a loopback address: set --token"),
        (["--token", "short"], "--token: 5 characters is too short"),
        (["--token", "   spaces   inside   "], "--token: a bearer token is letters"),
        (["--cors-origin", "yasgui.example/path"], "--cors-origin: 'yasgui.example/path' is not an origin"),
    ],
)
def test_serve_refuses_a_public_bind_without_a_token_and_weak_tokens(tmp_path, options, message):
    url = f"sqlite:///{tmp_path / 'log.db'}"
    result = subprocess.run(
        serve_command(url, free_port(), *options),
        capture_output=True,
        text=True,
        timeout=120,
        env={k: v for k, v in os.environ.items() if k != "AMRORCH_HTTP_TOKEN"},
    )
    assert result.returncode == 2, result.stderr
    assert message in result.stderr and len(result.stderr.strip().splitlines()) == 1


@pytest.mark.slow
def test_a_full_queue_is_503_with_retry_after_and_the_rest_still_answers(tmp_path):
    url = case_41_log(tmp_path)
    slow = "SELECT (COUNT(*) AS ?n) WHERE { ?a ?b ?c . ?d ?e ?f . ?g ?h ?i . ?j ?k ?l }"
    with sparql_server(url, "--concurrency", "1", "--queue", "1", "--timeout", "3") as base:
        statuses: list[int] = []

        def ask_slow():
            statuses.append(httpx.get(base, params={"query": slow}, timeout=60).status_code)

        threads = [threading.Thread(target=ask_slow) for _ in range(2)]
        for thread in threads:
            thread.start()
            time.sleep(0.3)
        started = time.monotonic()
        full = httpx.get(base, params={"query": "ASK {}"}, timeout=60)
        assert full.status_code == 503 and full.headers["retry-after"] == "3"
        assert time.monotonic() - started < 1.0, "a full queue answers at once"
        for thread in threads:
            thread.join(60)
        assert sorted(statuses) == [503, 503]  # both ran out of time, one after the other
        answered = httpx.get(base, params={"query": "ASK {}"}, timeout=60)
        assert answered.status_code == 200 and json.loads(answered.text)["boolean"] is True
