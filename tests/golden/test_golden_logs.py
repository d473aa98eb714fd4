"""The committed logs of case studies 4.1 and 4.2 against the current code: replay, re-run, and a mutated line."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from orchestrator.cli import app
from orchestrator.replay import verify
from tests.golden.goldens import CASES, first_difference, golden_lines, golden_path, load_golden, record


@pytest.fixture(scope="module")
def rerun(tmp_path_factory):
    """The case's log as the current code writes it, recorded once per module."""
    runs: dict[str, list[str]] = {}

    def get(name: str) -> list[str]:
        if name not in runs:
            runs[name] = record(name, tmp_path_factory.mktemp(name))
        return runs[name]

    return get


def _describe(reports) -> str:
    return "\n".join(r.divergence.describe() for r in reports if not r.identical)


@pytest.mark.parametrize("name", list(CASES))
def test_golden_log_replays_without_divergence(name, sqlite_url):
    with load_golden(golden_path(name), sqlite_url) as store:
        reports = verify(store)
    assert [r.mission_id for r in reports] == [CASES[name]().mission_id]
    assert all(r.identical and r.finished for r in reports), _describe(reports)
    result = CliRunner().invoke(app, ["replay", "--all", "--verify", "--db", sqlite_url])
    assert result.exit_code == 0, result.output
    assert "identical" in result.output


def test_golden_log_replays_on_postgresql(pg_url):
    with load_golden(golden_path("case_4_2"), pg_url) as store:
        assert store.last_position() == len(golden_lines(golden_path("case_4_2")))
        reports = verify(store)
    assert reports and all(r.identical for r in reports), _describe(reports)


@pytest.mark.parametrize("name", list(CASES))
def test_running_the_case_now_logs_the_golden_log(name, rerun):
    path = golden_path(name)
    difference = first_difference(golden_lines(path), rerun(name), str(path))
    assert difference is None, difference


def _line_of(lines: list[str], event_type: str) -> int:
    return next(n for n, text in enumerate(lines, start=1) if json.loads(text)["type"] == event_type)


def test_a_mutated_golden_line_is_reported_at_that_line(tmp_path, sqlite_url, rerun):
    path = golden_path("case_4_1")
    lines = golden_lines(path)
    n = _line_of(lines, "RecoveryDecided")
    obj = json.loads(lines[n - 1])
    assert obj["payload"]["strategy"] == "ChangeForEquivalentTask"
    obj["payload"]["strategy"] = "RetryTask"
    mutated = tmp_path / "case_4_1.jsonl"
    mutated.write_text("".join(t + "\n" for t in [*lines[: n - 1], json.dumps(obj), *lines[n:]]))

    with load_golden(mutated, sqlite_url) as store:
        (report,) = verify(store)
    assert report.divergence is not None and report.divergence.position == n
    assert "strategy: expected 'RetryTask', actual 'ChangeForEquivalentTask'" in report.divergence.describe()

    difference = first_difference(golden_lines(mutated), rerun("case_4_1"), str(mutated))
    assert difference is not None
    assert difference.startswith(
        f"{mutated}:{n}: RecoveryDecided on mission-case-4-1 differs in "
        "payload.strategy: golden 'RetryTask', now 'ChangeForEquivalentTask'"
    )


def test_a_missing_or_extra_line_is_reported_where_the_logs_part():
    lines = golden_lines(golden_path("case_4_1"))
    assert first_difference(lines, lines[:-1], "g.jsonl").startswith(
        f"g.jsonl:{len(lines)}: the golden log has {len(lines)} lines, the re-run {len(lines) - 1}; "
        "only the golden log has"
    )
    wall = _line_of(lines, "PlanProduced")
    obj = json.loads(lines[wall - 1])
    obj["payload"]["wall_time"] = 12.5  # a wall-clock reading is never a difference
    assert first_difference(lines, [*lines[: wall - 1], json.dumps(obj), *lines[wall:]], "g.jsonl") is None
