"""The example history queries in docs/queries/ answer what they say over recorded histories."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import pytest
from typer.testing import CliRunner

from orchestrator import events as ev
from orchestrator.cli import app
from orchestrator.knowledge.bootstrap import ensure_world_loaded
from orchestrator.knowledge.projection import Projection
from orchestrator.knowledge.sparql import run_query
from orchestrator.store import ANY_VERSION, NewEvent, open_store
from tests.knowledge.histories import append_case_41

QUERIES = Path(__file__).resolve().parents[2] / "docs" / "queries"


def _local(value: str) -> str:
    return value.rsplit("#", 1)[-1].rsplit("/", 1)[-1]


@pytest.fixture
def history(store, tmp_path):
    """Case 4.1 on robot idmind twice (one completes, one aborts after CallHelp), and a
    PathPlanningProblem on robot r2 answered 4 s later."""
    append_case_41(store, "m1")
    append_case_41(store, "m2", t0=100.0, complete=False)
    store.append("mission-m2", [NewEvent(ev.MissionAborted("m2", "operator"), sim_time=130.0)], ANY_VERSION)
    mission = "mission-m3"
    store.append(
        mission,
        [
            NewEvent(ev.GoalAccepted("m3", "r2", ({"order_id": "o3", "component_type": "cylinder"},)), sim_time=200.0),
            NewEvent(
                ev.FailureDetected("m3", "f1", "mpc", ("move_base", "r2"), "no path", "PathPlanningProblem"),
                sim_time=210.0,
            ),
            NewEvent(ev.RecoveryDecided("m3", "f1", "CallHelp", "t2-r5"), sim_time=211.0),
            NewEvent(ev.PlanAdapted("m3", "p1", "p2", "f1"), sim_time=214.0),
            NewEvent(ev.PlanAdapted("m3", "p2", "p3", "f1"), sim_time=220.0),
            NewEvent(ev.MissionCompleted("m3"), sim_time=230.0),
        ],
        ANY_VERSION,
    )
    with Projection(tmp_path / "p") as projection:
        projection.catch_up(store)
        yield projection


def _run(projection: Projection, name: str) -> list[dict[str, str]]:
    body = run_query(projection.store, (QUERIES / name).read_text(), "csv").body.decode()
    return [{k: _local(v) for k, v in row.items()} for row in csv.DictReader(io.StringIO(body))]


def test_failures_by_kind_and_robot(history) -> None:
    expected = [
        {"robot": "idmind", "kind": "ObjectNotFound", "failures": "2"},
        {"robot": "r2", "kind": "PathPlanningProblem", "failures": "1"},
    ]
    assert _run(history, "failures-by-kind-and-robot.rq") == expected
    assert _run(history, "failures-by-diagnosed-class-and-robot.rq") == expected


def test_diagnosed_class_wins_over_the_reported_kind(store, tmp_path) -> None:
    store.append(
        "mission-m5",
        [
            NewEvent(ev.GoalAccepted("m5", "idmind", ()), sim_time=1.0),
            NewEvent(
                ev.FailureDetected("m5", "f1", "bt", ("move_base",), "stuck", "PathPlanningProblem"), sim_time=2.0
            ),
            NewEvent(
                ev.FailureDiagnosed(
                    "m5",
                    "f1",
                    "CollisionWithFixedObject",
                    ("RobotNavigationFailures",),
                    "n",
                    "Low",
                    "Flexible",
                    "Available",
                ),
                sim_time=3.0,
            ),
        ],
        ANY_VERSION,
    )
    with Projection(tmp_path / "d") as projection:
        projection.catch_up(store)
        assert _run(projection, "failures-by-diagnosed-class-and-robot.rq") == [
            {"robot": "idmind", "kind": "CollisionWithFixedObject", "failures": "1"}
        ]
        assert _run(projection, "failures-by-kind-and-robot.rq") == [
            {"robot": "idmind", "kind": "PathPlanningProblem", "failures": "1"}
        ]


def test_failures_by_category_follow_the_taxonomy(history) -> None:
    rows = {r["category"]: r["failures"] for r in _run(history, "failures-by-category.rq")}
    assert rows["InaccurateInventory"] == "2"
    assert rows["RobotNavigationFailures"] == "1"


def test_recovery_strategy_success_rates(history) -> None:
    assert _run(history, "recovery-strategy-success.rq") == [
        {"strategy": "ChangeForEquivalentTask", "decisions": "2", "succeeded": "1", "success_percent": "50"},
        {"strategy": "CallHelp", "decisions": "1", "succeeded": "1", "success_percent": "100"},
    ]


def test_time_from_failure_to_new_plan(history) -> None:
    rows = _run(history, "failure-to-new-plan.rq")
    assert [(r["mission"], r["kind"], float(r["seconds"])) for r in rows] == [
        ("m1", "ObjectNotFound", 2.0),
        ("m2", "ObjectNotFound", 2.0),
        ("m3", "PathPlanningProblem", 4.0),
    ]
    means = {r["kind"]: float(r["mean_seconds"]) for r in _run(history, "mean-time-to-new-plan-by-kind.rq")}
    assert means == {"ObjectNotFound": 2.0, "PathPlanningProblem": 4.0}


def test_listing_files_answer_table_3_through_the_cli(tmp_path) -> None:
    url = f"sqlite:///{tmp_path / 'd.db'}"
    with open_store(url) as store:
        ensure_world_loaded(store)
    one = CliRunner().invoke(app, ["sparql", "--db", url, "--format", "csv", "--file", str(QUERIES / "listing-1.rq")])
    two = CliRunner().invoke(app, ["sparql", "--db", url, "--format", "csv", "-f", str(QUERIES / "listing-2.rq")])
    assert one.exit_code == 0 and two.exit_code == 0, one.output + two.output
    count = {_local(r["location"]): int(r["count"]) for r in csv.DictReader(io.StringIO(one.stdout))}
    usage = {_local(r["component"]): int(r["usage"]) for r in csv.DictReader(io.StringIO(two.stdout))}
    assert {k: (count[k], usage[k]) for k in count} == {
        "workstation_3": (10, 5),
        "workstation_2": (15, 10),
        "workstation_1": (5, 20),
    }


def test_cli_needs_exactly_one_of_query_and_file(tmp_path) -> None:
    url = f"sqlite:///{tmp_path / 'x.db'}"
    neither = CliRunner().invoke(app, ["sparql", "--db", url])
    both = CliRunner().invoke(app, ["sparql", "--db", url, "--file", "x.rq", "ASK {}"])
    missing = CliRunner().invoke(app, ["sparql", "--db", url, "--file", str(tmp_path / "none.rq")])
    assert neither.exit_code == both.exit_code == missing.exit_code == 2
    assert "one of them" in neither.stderr and "none.rq" in missing.stderr
