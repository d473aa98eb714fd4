"""`amrorch missions` and `amrorch audit` (and their `mission list` / `mission audit` names) on a real log."""

from __future__ import annotations

import json

from typer.testing import CliRunner

from orchestrator.cli import app

runner = CliRunner()


def test_missions_and_audit_of_a_case_study(sqlite_url):
    ran = runner.invoke(app, ["mission", "case", "4.1", "--db", sqlite_url, "--mission", "c41"])
    assert ran.exit_code == 0, ran.output
    listed = runner.invoke(app, ["missions", "--db", sqlite_url])
    assert listed.exit_code == 0, listed.output
    header, row = listed.output.splitlines()
    assert header.split() == ["MISSION", "STATE", "SIM", "WALL", "EVENTS"]
    assert row.split()[:2] == ["c41", "completed"]
    assert runner.invoke(app, ["mission", "list", "--db", sqlite_url]).output == listed.output
    audited = runner.invoke(app, ["audit", "c41", "--db", sqlite_url, "--format", "json"])
    assert audited.exit_code == 0, audited.output
    timeline = json.loads(audited.output)
    text = json.dumps(timeline)
    assert "GoalAccepted" in text and "MissionCompleted" in text and "Table" in text  # the rule that fired
    md = runner.invoke(app, ["audit", "c41", "--db", sqlite_url, "--format", "md"])
    assert md.exit_code == 0 and md.output.lstrip().startswith("|")


def test_audit_names_what_is_wrong(sqlite_url):
    assert runner.invoke(app, ["db", "upgrade", "--db", sqlite_url]).exit_code == 0  # a log, without mission nope
    unknown = runner.invoke(app, ["audit", "nope", "--db", sqlite_url])
    assert unknown.exit_code != 0 and "no mission 'nope'" in unknown.output
    bad = runner.invoke(app, ["audit", "nope", "--db", sqlite_url, "--format", "yaml"])
    assert bad.exit_code != 0 and "--format must be table, json, md or btlog" in bad.output
