"""`amrorch replay`: exit codes and what it prints."""

from __future__ import annotations

import json
import sqlite3

import pytest
from typer.testing import CliRunner

from orchestrator.cli import app
from orchestrator.runtime.cases import case_4_1, run_case
from orchestrator.store import open_store


@pytest.fixture(scope="module")
def db(tmp_path_factory):
    path = tmp_path_factory.mktemp("cli") / "log.db"
    with open_store(f"sqlite:///{path}") as store:
        run_case(case_4_1("m1"), store)
    return path


def _run(*args: str):
    return CliRunner().invoke(app, ["replay", *args])


def test_verify_of_a_clean_log_exits_0(db):
    result = _run("--all", "--verify", "--db", f"sqlite:///{db}")
    assert result.exit_code == 0, result.output
    assert "m1: identical" in result.output


def test_verify_prints_the_first_divergence_and_exits_1(db, tmp_path):
    copy = tmp_path / "copy.db"
    copy.write_bytes(db.read_bytes())
    with sqlite3.connect(copy) as conn:
        position, payload = conn.execute(
            "SELECT position, payload FROM events WHERE event_type = 'FailureDiagnosed'"
        ).fetchone()
        data = json.loads(payload) | {"narrative": "TemporaryIssue"}
        conn.execute("UPDATE events SET payload = ? WHERE position = ?", (json.dumps(data), position))
    result = _run("m1", "--verify", "--db", f"sqlite:///{copy}")
    assert result.exit_code == 1
    assert f"first divergence at position {position}" in result.output
    assert "narrative: expected 'TemporaryIssue', actual 'EquivalentTaskExists'" in result.output


def test_unknown_mission_is_a_one_line_error_exit_2(db):
    result = _run("nope", "--verify", "--db", f"sqlite:///{db}")
    assert result.exit_code == 2
    assert result.output.strip() == f"amrorch: error: no mission 'nope' in sqlite:///{db}"


def test_what_if_prints_where_the_histories_part_and_the_end(db, tmp_path):
    policy = tmp_path / "policy.toml"
    policy.write_text("replanning_attempts = 0\nglobal_recovery_attempts = 0\n")
    result = _run("m1", "--policy", str(policy), "--db", f"sqlite:///{db}")
    assert result.exit_code == 0, result.output
    assert "the histories part at position" in result.output
    assert "recorded:    completed" in result.output
    assert "alternative: aborted" in result.output


def test_a_bad_policy_file_names_the_file_and_field_exit_2(db, tmp_path):
    policy = tmp_path / "policy.toml"
    policy.write_text("replanning_attempts = 1.5\n")
    result = _run("m1", "--policy", str(policy), "--db", f"sqlite:///{db}")
    assert result.exit_code == 2
    assert f"{policy}: field 'replanning_attempts' must be int, got 1.5" in result.output


@pytest.mark.parametrize(
    "args",
    [
        ("m1",),
        ("m1", "--verify", "--policy", "x.toml"),
        ("--verify",),
        ("m1", "--all", "--verify"),
        ("m1", "--verify", "--from", "3"),
    ],
)
def test_contradictory_options_exit_2(db, args):
    result = _run(*args, "--db", f"sqlite:///{db}")
    assert result.exit_code == 2, result.output
    assert result.output.startswith("amrorch: error:")
