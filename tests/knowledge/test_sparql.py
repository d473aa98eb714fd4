"""Query execution and the `amrorch sparql` / `amrorch projection` / `db upgrade` commands."""

from __future__ import annotations

import json

import pytest
from pyoxigraph import Store
from typer.testing import CliRunner

from orchestrator.cli import app
from orchestrator.knowledge.bootstrap import ensure_world_loaded
from orchestrator.knowledge.sparql import QuerySyntaxError, UpdateNotAllowed, is_update, run_query
from orchestrator.knowledge.world import LISTING_1, LISTING_2, lab_world_path
from orchestrator.store import open_store
from tests.knowledge.histories import append_case_41

LISTING_1_VERBATIM = (
    "SELECT ?location (COUNT(?component) AS ?count) WHERE { ?component rdf:type on:box . "
    "?component on:hasLocation ?location . } GROUP BY ?location"
)
TABLE_3 = {"workstation_3": (10, 5), "workstation_2": (15, 10), "workstation_1": (5, 20)}


@pytest.fixture
def lab() -> Store:
    store = Store()
    store.load(path=str(lab_world_path()))
    return store


def _local(iri: str) -> str:
    return iri.rsplit("#", 1)[-1]


def test_listings_1_and_2_answer_table_3_in_every_format(lab) -> None:
    counts = json.loads(run_query(lab, LISTING_1.format(component_type="box"), "json").body)
    minima = run_query(lab, LISTING_2.format(location_class="workstation"), "csv").body.decode().splitlines()
    count = {_local(b["location"]["value"]): int(b["count"]["value"]) for b in counts["results"]["bindings"]}
    usage = {_local(line.split(",")[0]): int(line.split(",")[1]) for line in minima[1:]}
    assert {k: (count[k], usage[k]) for k in count} == TABLE_3 and usage.keys() == count.keys()
    tsv = run_query(lab, LISTING_1_VERBATIM, "tsv")
    assert tsv.media_type == "text/tab-separated-values"
    assert sorted(tsv.body.decode().splitlines()[1:]) == sorted(
        f"<http://www.semanticweb.org/idmind#{k}>\t{c}" for k, (c, _) in TABLE_3.items()
    )


def test_table_format_prints_prefixed_names_and_a_row_count(lab) -> None:
    table = run_query(lab, LISTING_1_VERBATIM + " ORDER BY ?location", "table").body.decode()
    assert table.splitlines()[0].split() == ["?location", "?count"]
    assert "on:workstation_1  5" in table and table.rstrip().endswith("(3 rows)")
    assert run_query(lab, "ASK { on:idmind a cora:Robot }", "table").body == b"true\n"


def test_construct_answers_rdf(lab) -> None:
    construct = "CONSTRUCT { ?c on:hasLocation on:warehouse_2 } WHERE { ?c on:hasLocation on:warehouse_2 }"
    out = run_query(lab, construct, "ntriples")
    assert out.media_type == "application/n-triples" and out.body.count(b"\n") == 5
    linked = run_query(lab, construct, "json")  # `json` of a graph is JSON-LD
    assert linked.media_type == "application/ld+json" and len(json.loads(linked.body)) == 5


@pytest.mark.parametrize(
    "text",
    [
        "INSERT DATA { <a:b> <a:c> <a:d> }",
        "PREFIX on: <http://x#>\n# a comment\n delete where { ?s ?p ?o }",
        "BASE <http://x/> LOAD <http://example.org/x>",
        "CLEAR ALL",
        "drop graph <a:g>",
        "WITH <a:g> DELETE { ?s ?p ?o } WHERE { ?s ?p ?o }",
    ],
)
def test_updates_are_refused(lab, text) -> None:
    assert is_update(text)
    with pytest.raises(UpdateNotAllowed, match="read-only"):
        run_query(lab, text)


def test_queries_are_not_mistaken_for_updates() -> None:
    assert not is_update("PREFIX insert: <http://x#> SELECT * WHERE { ?s insert:p ?o }")
    assert not is_update("# DELETE\nASK { ?s ?p ?o }")


def test_malformed_query_names_line_and_column_on_one_line(lab) -> None:
    with pytest.raises(QuerySyntaxError, match=r"malformed SPARQL query: error at 2:\d+") as info:
        run_query(lab, "SELECT ?x\nWHERE { ?x ?p }")
    assert "\n" not in str(info.value)


# -- CLI ---------------------------------------------------------------------------


def test_cli_answers_listing_1_out_of_the_box_on_a_fresh_database(tmp_path) -> None:
    url = f"sqlite:///{tmp_path / 'fresh.db'}"
    result = CliRunner().invoke(app, ["sparql", "--db", url, "--format", "json", LISTING_1_VERBATIM])
    assert result.exit_code == 0, result.output
    bindings = json.loads(result.stdout)["results"]["bindings"]
    assert {_local(b["location"]["value"]): int(b["count"]["value"]) for b in bindings} == {
        k: c for k, (c, _) in TABLE_3.items()
    }
    assert (tmp_path / "fresh.db.oxigraph").is_dir()


def test_cli_table_and_csv_over_history(tmp_path) -> None:
    url = f"sqlite:///{tmp_path / 'h.db'}"
    with open_store(url) as store:
        ensure_world_loaded(store)
        append_case_41(store)
    query = "SELECT ?kind (COUNT(?f) AS ?n) WHERE { ?f a fro:TaskFailure, ?kind . FILTER(?kind != fro:TaskFailure) } GROUP BY ?kind ORDER BY ?kind"
    table = CliRunner().invoke(app, ["sparql", query, "--db", url])
    assert table.exit_code == 0, table.output
    assert "amr:InaccurateInventory  1" in table.stdout and "amr:ObjectNotFound" in table.stdout
    csv = CliRunner().invoke(app, ["sparql", "query", "--db", url, "--format", "csv", query])
    assert csv.stdout.splitlines()[0] == "kind,n"


def test_cli_malformed_query_is_one_line_and_non_zero(tmp_path) -> None:
    result = CliRunner().invoke(app, ["sparql", "--db", f"sqlite:///{tmp_path / 'x.db'}", "SELECT ?x WHERE {"])
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("amrorch: error: malformed SPARQL query: error at 1:")


def test_cli_refuses_updates_and_unknown_formats(tmp_path) -> None:
    url = f"sqlite:///{tmp_path / 'x.db'}"
    update = CliRunner().invoke(app, ["sparql", "--db", url, "INSERT DATA { <a:b> <a:c> <a:d> }"])
    assert update.exit_code == 1 and "read-only" in update.stderr
    bad = CliRunner().invoke(app, ["sparql", "--db", url, "--format", "yaml", "ASK {}"])
    assert bad.exit_code == 2 and "--format 'yaml'" in bad.stderr


def test_db_upgrade_loads_the_lab_world_once(tmp_path) -> None:
    url = f"sqlite:///{tmp_path / 'u.db'}"
    for _ in range(2):
        assert CliRunner().invoke(app, ["db", "upgrade", "--db", url]).exit_code == 0
    with open_store(url) as store:
        world = store.read_stream("world")
        assert [r.event_type for r in world] == ["WorldLoaded"]
        assert world[0].command_id == "world-load-lab"
        assert ensure_world_loaded(store) is None


def test_projection_rebuild_and_status_commands(tmp_path) -> None:
    url = f"sqlite:///{tmp_path / 'r.db'}"
    with open_store(url) as store:
        ensure_world_loaded(store)
        append_case_41(store)
        last = store.last_position()
    rebuilt = CliRunner().invoke(app, ["projection", "rebuild", "--db", url])
    assert rebuilt.exit_code == 0, rebuilt.output
    assert f"up to position {last}" in rebuilt.stdout and "skipped: none" in rebuilt.stdout
    status = CliRunner().invoke(app, ["projection", "status", "--db", url])
    assert f"at position {last} of {last} (0 behind)" in status.stdout and "format current" in status.stdout


@pytest.mark.slow
def test_cli_timeout_cancels_a_long_query_in_one_line(tmp_path) -> None:
    url = f"sqlite:///{tmp_path / 't.db'}"
    slow = "SELECT (COUNT(*) AS ?n) WHERE { ?a ?b ?c . ?d ?e ?f . ?g ?h ?i . ?j ?k ?l }"
    result = CliRunner().invoke(app, ["sparql", "--db", url, "--timeout", "1", slow])
    assert result.exit_code == 1 and result.stderr.strip() == "amrorch: error: query cancelled: it ran longer than 1s"
    fast = CliRunner().invoke(app, ["sparql", "--db", url, "--timeout", "60", "--format", "csv", LISTING_1_VERBATIM])
    assert fast.exit_code == 0 and len(fast.stdout.splitlines()) == 4


def test_federated_queries_are_refused(lab) -> None:
    from orchestrator.knowledge.sparql import ServiceNotAllowed, uses_service

    query = "SELECT * WHERE { SERVICE <http://127.0.0.1:9/sparql> { ?s ?p ?o } }"
    with pytest.raises(ServiceNotAllowed, match="SERVICE"):
        run_query(lab, query)
    assert uses_service("select * { service silent <http://x/> { ?s ?p ?o } }")
    assert not uses_service('SELECT ?s WHERE { ?s <http://x/SERVICE> "SERVICE" ; ex:SERVICE ?o } # SERVICE')
