"""A mission's log, projected into the SPARQL store, answers the history queries of docs/queries."""

from __future__ import annotations

import json
from pathlib import Path

from orchestrator.knowledge.projection import Projection
from orchestrator.knowledge.sparql import run_query
from orchestrator.runtime.cases import case_4_2
from tests.mission.helpers import run, store_at

DOCS = Path(__file__).resolve().parents[2] / "docs" / "queries"


def _rows(store, name: str) -> list[dict]:
    body = run_query(store, (DOCS / name).read_text(), "json").body
    data = json.loads(body)
    return [{k: v["value"] for k, v in b.items()} for b in data["results"]["bindings"]]


def test_case_4_2_history_is_queryable(tmp_path):
    with store_at(tmp_path) as log:
        run(case_4_2("m42"), log)
        projection = Projection(tmp_path / "log.db.oxigraph")
        try:
            projection.catch_up(log)
            failures = _rows(projection.store, "failures-by-kind-and-robot.rq")
            assert [(r["kind"].rsplit("#", 1)[-1], r["failures"]) for r in failures] == [("PathPlanningProblem", "1")]
            strategies = _rows(projection.store, "recovery-strategy-success.rq")
            assert [r["strategy"].rsplit("#", 1)[-1] for r in strategies] == ["ChangeForEquivalentTask"]
            (timing,) = _rows(projection.store, "failure-to-new-plan.rq")
            assert float(timing["seconds"]) == 0.0  # the new plan is dispatched in the failure's tick
        finally:
            projection.close()
