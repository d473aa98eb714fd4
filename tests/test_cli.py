"""The `amrorch` CLI: db, events, demo, and its error paths (CliRunner and real subprocesses)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

from typer.testing import CliRunner

from orchestrator.cli import app
from orchestrator.store import NO_STREAM, open_store
from orchestrator.store.migrate import head_revision
from tests.store.contract import ping

runner = CliRunner()


def _amrorch(*args: str, env: dict | None = None, timeout: float = 60) -> subprocess.CompletedProcess:
    amrorch = Path(sys.executable).with_name("amrorch")
    return subprocess.run(
        [str(amrorch), *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        env={**os.environ, **(env or {})},
    )


def test_db_upgrade_and_current(sqlite_url):
    result = runner.invoke(app, ["db", "upgrade", "--db", sqlite_url])
    assert result.exit_code == 0, result.output
    head = head_revision()
    assert f"at revision {head}" in result.output
    result = runner.invoke(app, ["db", "current", "--db", sqlite_url])
    assert result.exit_code == 0
    assert f"current {head}, head {head}" in result.output


def test_db_url_from_environment(sqlite_url, monkeypatch):
    monkeypatch.setenv("AMRORCH_DATABASE_URL", sqlite_url)
    result = runner.invoke(app, ["db", "current"])
    assert sqlite_url in result.output


def test_events_show_tail_and_stats(sqlite_url):
    with open_store(sqlite_url) as store:
        store.append("mission-m1", [ping(i) for i in range(3)], NO_STREAM, sim_time=1.25)
        store.append("robot-idmind", [ping(9)], NO_STREAM)
    shown = runner.invoke(app, ["events", "show", "mission-m1", "--db", sqlite_url])
    assert shown.exit_code == 0
    assert shown.output.count("ContractPinged") == 3 and "t=1.25" in shown.output
    tail = runner.invoke(app, ["events", "tail", "-n", "2", "--json", "--db", sqlite_url])
    lines = [json.loads(line) for line in tail.output.splitlines()]
    assert [line["position"] for line in lines] == [3, 4]
    assert lines[1]["stream_id"] == "robot-idmind" and lines[1]["payload"]["count"] == 9
    stats = runner.invoke(app, ["events", "stats", "--json", "--db", sqlite_url])
    assert json.loads(stats.output)["by_stream_kind"] == {"mission": 3, "robot": 1}


def test_events_show_unknown_stream_is_an_error(sqlite_url):
    assert runner.invoke(app, ["db", "upgrade", "--db", sqlite_url]).exit_code == 0
    result = runner.invoke(app, ["events", "show", "mission-nope", "--db", sqlite_url])
    assert result.exit_code == 2
    assert "mission-nope" in result.output


def test_commands_that_read_a_log_refuse_a_sqlite_path_that_holds_none(tmp_path):
    missing, garbage = tmp_path / "typo.db", tmp_path / "notes.db"
    garbage.write_text("not a database\n")
    for command in (["missions"], ["replay", "--all", "--verify"], ["events", "stats"], ["audit", "m1"]):
        result = runner.invoke(app, [*command, "--db", f"sqlite:///{missing}"])
        assert result.exit_code == 2 and "no such database file" in result.output, (command, result.output)
        result = runner.invoke(app, [*command, "--db", f"sqlite:///{garbage}"])
        assert result.exit_code == 2 and "file is not a database" in result.output, (command, result.output)
    assert not missing.exists() and garbage.read_text() == "not a database\n"


def test_unreachable_database_is_one_line_naming_the_url_without_password():
    result = _amrorch("events", "stats", "--db", "postgresql://amr:s3cret@127.0.0.1:1/fleet")
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert "127.0.0.1:1/fleet" in lines[0] and "amr:***@" in lines[0]
    assert "s3cret" not in result.stderr


def test_events_tail_follow_prints_new_events_live(sqlite_url):
    with open_store(sqlite_url) as store:
        store.append("mission-a", [ping(0)], NO_STREAM)
        amrorch = Path(sys.executable).with_name("amrorch")
        proc = subprocess.Popen(
            [str(amrorch), "events", "tail", "--follow", "--json", "--db", sqlite_url],
            stdout=subprocess.PIPE,
            text=True,
        )
        try:
            first = json.loads(proc.stdout.readline())
            store.append("mission-a", [ping(1)], 1)
            start = time.monotonic()
            second = json.loads(proc.stdout.readline())
            assert time.monotonic() - start < 10
        finally:
            proc.terminate()
            proc.wait(10)
    assert (first["position"], second["position"]) == (1, 2)


def test_logs_are_json_when_not_on_a_terminal(tmp_path):
    url = f"sqlite:///{tmp_path / 'x.db'}"
    result = _amrorch("--log-level", "info", "db", "upgrade", "--db", url)
    assert result.returncode == 0
    records = [json.loads(line) for line in result.stderr.strip().splitlines()]
    assert any(r["event"] == "schema.upgraded" and r["after"] == head_revision() for r in records)


def test_demo_runs_end_to_end(tmp_path):
    url = f"sqlite:///{tmp_path / 'demo.db'}"
    result = runner.invoke(app, ["demo", "--db", url])
    assert result.exit_code == 0, result.output
    assert "outcome: completed; delivered order_1" in result.output
    assert "chosen: workstation_2" in result.output
    assert "Table2Rule2" in result.output
