"""Replay verification: both case-study logs re-derive clean; a mutated log diverges where it should."""

from __future__ import annotations

import json
import shutil
import sqlite3
from dataclasses import replace

import pytest

from orchestrator.mission.cases import case_4_1, case_4_2, run_case
from orchestrator.replay import verify
from orchestrator.store import open_store


@pytest.fixture(scope="module")
def case_log(tmp_path_factory):
    """A log holding case 4.1 and then case 4.2, each from the lab's initial world."""
    from orchestrator.knowledge.bootstrap import lab_world_event

    path = tmp_path_factory.mktemp("cases") / "log.db"
    with open_store(f"sqlite:///{path}") as store:
        run_case(case_4_1("m41"), store)
        store.append("world", [lab_world_event()], -1, sim_time=0.0)  # the lab restocked between missions
        run_case(case_4_2("m42"), store)
    return path


def _copy(case_log, tmp_path):
    target = tmp_path / "copy.db"
    shutil.copy(case_log, target)
    return target


def _position(db, event_type: str, stream: str = "mission-m41", nth: int = 0, where=lambda p: True) -> int:
    with sqlite3.connect(db) as conn:
        rows = conn.execute(
            "SELECT position, payload FROM events WHERE event_type = ? AND stream_id = ? ORDER BY position",
            (event_type, stream),
        ).fetchall()
    return [pos for pos, payload in rows if where(json.loads(payload))][nth]


def _rewrite(db, position: int, **changes) -> None:
    with sqlite3.connect(db) as conn:
        (payload,) = conn.execute("SELECT payload FROM events WHERE position = ?", (position,)).fetchone()
        data = json.loads(payload)
        data.update(changes)
        conn.execute("UPDATE events SET payload = ? WHERE position = ?", (json.dumps(data), position))


def test_both_case_study_logs_replay_identically(case_log):
    with open_store(f"sqlite:///{case_log}") as store:
        reports = verify(store)
    assert [r.mission_id for r in reports] == ["m41", "m42"]
    assert all(r.identical for r in reports), [r.divergence.describe() for r in reports if r.divergence]
    # Every decision of both missions was re-derived and compared.
    assert next(r.decisions for r in reports) >= 30 and reports[1].decisions >= 40


def test_a_rewritten_recovery_decision_diverges_at_its_own_position(case_log, tmp_path):
    db = _copy(case_log, tmp_path)
    position = _position(db, "RecoveryDecided")
    _rewrite(db, position, rule="Table2Rule9")
    with open_store(f"sqlite:///{db}") as store:
        (report,) = verify(store, "m41")
    d = report.divergence
    assert d is not None and d.position == position
    assert d.expected_type == d.actual_type == "RecoveryDecided"
    assert (d.expected["rule"], d.actual["rule"]) == ("Table2Rule9", "Table2Rule2")
    assert any(line.strip().startswith("rule:") for line in d.differences())
    assert f"position {position}" in d.describe()


def test_a_rewritten_action_result_diverges_at_the_next_decision(case_log, tmp_path):
    db = _copy(case_log, tmp_path)
    position = _position(db, "ActionFinished", where=lambda p: p["action"] == "move_base")
    _rewrite(db, position, status="FAILURE", failure_kind="PathPlanningProblem", detail="no path")
    with open_store(f"sqlite:///{db}") as store:
        (report,) = verify(store, "m41")
    d = report.divergence
    # The mutated result is an input the replay accepts; the robot then started the next
    # action, where the replay detects a failure instead.
    assert d is not None and d.position == position + 1
    assert (d.expected_type, d.actual_type) == ("ActionStarted", "FailureDetected")
    assert d.actual["failure_kind"] == "PathPlanningProblem"


def test_a_plan_for_another_task_diverges_on_the_input_hash(case_log, tmp_path):
    db = _copy(case_log, tmp_path)
    position = _position(db, "PlanProduced", stream="mission-m42")
    _rewrite(db, position, input_hash="0" * 64)
    with open_store(f"sqlite:///{db}") as store:
        reports = verify(store)
    assert reports[0].identical
    d = reports[1].divergence
    assert d is not None and d.position == position and d.expected_type == "PlanProduced"
    assert d.expected["input_hash"] == "0" * 64 and d.actual["input_hash"] != "0" * 64


def test_verify_never_writes_to_the_log_it_verifies(case_log):
    with open_store(f"sqlite:///{case_log}") as store:
        before = store.last_position()
        verify(store, "m42")
        assert store.last_position() == before


def test_a_mission_still_running_verifies_up_to_where_its_log_ends(case_log, tmp_path):
    db = _copy(case_log, tmp_path)
    cut = _position(db, "ActionStarted", nth=3)  # m41 is moving to the workstation, m42 not begun
    with sqlite3.connect(db) as conn:
        conn.execute("DELETE FROM events WHERE position > ?", (cut,))
    with open_store(f"sqlite:///{db}") as store:
        (report,) = verify(store)
        recorded = [
            r
            for r in store.read_stream("mission-m41")
            if r.event_type not in ("SimulationStarted", "PolicyConfigured", "GoalAccepted")
        ]
    assert report.identical and not report.finished
    assert report.decisions == len(recorded)


def _reports(db, mission_id=None, *, skip_settled=True):
    with open_store(f"sqlite:///{db}") as store:
        return verify(store, mission_id, skip_settled=skip_settled)


def _same_without_skipping(db, mission_id=None):
    """The reports of a replay that skips settled ticks, checked against one that runs every tick."""
    fast = _reports(db, mission_id)
    slow = _reports(db, mission_id, skip_settled=False)
    assert [replace(r, skipped_ticks=0) for r in fast] == slow
    assert all(r.skipped_ticks == 0 for r in slow)
    return fast


def test_skipping_settled_ticks_changes_no_report_and_skips_most_ticks(case_log):
    reports = _same_without_skipping(case_log)
    assert all(r.identical for r in reports)
    with open_store(f"sqlite:///{case_log}") as store:
        ticks = [
            max(r.event.tick for r in store.read_stream(f"mission-{m}") if r.event_type == "TreeTicked")
            for m in ("m41", "m42")
        ]
    assert [r.skipped_ticks > 0.8 * n for r, n in zip(reports, ticks)] == [True, True]


def _set_sim_time(db, position: int, delta: float) -> None:
    with sqlite3.connect(db) as conn:
        conn.execute("UPDATE events SET sim_time = sim_time + ? WHERE position = ?", (delta, position))


def test_an_action_result_recorded_later_diverges_at_its_position_when_ticks_are_skipped(case_log, tmp_path):
    db = _copy(case_log, tmp_path)
    position = _position(db, "ActionFinished", where=lambda p: p["action"] == "move_base")
    _set_sim_time(db, position, 3.0)  # mid-way through a settled stretch
    (report,) = _same_without_skipping(db, "m41")
    d = report.divergence
    # The replay finishes the action when the log now says it did; the next start then comes late.
    assert d is not None and d.position == position + 1 and d.expected_type == d.actual_type == "ActionStarted"
    assert d.actual_sim_time == pytest.approx(d.expected_sim_time + 3.0)


def test_an_order_recorded_later_diverges_where_it_was_planned_in_when_ticks_are_skipped(case_log, tmp_path):
    db = _copy(case_log, tmp_path)
    position = _position(db, "OrderAdded", stream="mission-m42")
    _set_sim_time(db, position, 5.0)
    reports = _same_without_skipping(db)
    d = reports[1].divergence
    # The mission halts its running action for the new order only once the order has arrived.
    assert reports[0].identical and d is not None and d.position == position + 1
    assert d.expected_type == d.actual_type == "ActionFinished"
    assert d.actual_sim_time == pytest.approx(d.expected_sim_time + 5.0)


def test_a_rewritten_action_result_diverges_alike_with_and_without_skipping(case_log, tmp_path):
    db = _copy(case_log, tmp_path)
    position = _position(db, "ActionFinished", stream="mission-m42", nth=2)
    _rewrite(db, position, status="FAILURE", failure_kind="PathPlanningProblem", detail="no path")
    reports = _same_without_skipping(db)
    assert reports[1].divergence is not None and reports[1].divergence.position == position + 1
