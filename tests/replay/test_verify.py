"""Replay verification: both case-study logs re-derive clean; a mutated log diverges where it should."""

from __future__ import annotations

import json
import shutil
import sqlite3

import pytest

from orchestrator.replay import verify
from orchestrator.runtime.cases import case_4_1, case_4_2, run_case
from orchestrator.store import open_store
from orchestrator.vocabulary import is_input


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


def test_a_rewritten_robot_report_diverges_at_the_decision_that_read_it(case_log, tmp_path):
    db = _copy(case_log, tmp_path)
    report_position = _position(
        db, "ActionEnded", stream="robot-idmind", where=lambda p: p["action_id"] == "m41/a3"
    )  # the move to the workstation
    _rewrite(db, report_position, status="FAILURE", failure_kind="PathPlanningProblem", detail="no path")
    finished = _position(db, "ActionFinished", where=lambda p: p["action_id"] == "m41/a3")
    with open_store(f"sqlite:///{db}") as store:
        (report,) = verify(store, "m41")
    d = report.divergence
    # The robot's report is an input the replay feeds as the log has it now: the mission's
    # record of the action's end, the next decision, is where the two part.
    assert d is not None and d.position == finished and d.expected_type == "ActionFinished"
    assert d.expected["status"] == "SUCCESS" and d.actual != d.expected


def test_a_rewritten_decision_diverges_at_its_own_position(case_log, tmp_path):
    db = _copy(case_log, tmp_path)
    position = _position(db, "ActionFinished", where=lambda p: p["action"] == "move_base")
    _rewrite(db, position, status="FAILURE", failure_kind="PathPlanningProblem", detail="no path")
    with open_store(f"sqlite:///{db}") as store:
        (report,) = verify(store, "m41")
    d = report.divergence
    assert d is not None and d.position == position and d.expected["status"] == "FAILURE"
    assert d.actual["status"] == "SUCCESS"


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
    cut = _position(db, "TreeTicked", nth=5)  # m41 is on its way, m42 not begun
    with sqlite3.connect(db) as conn:
        conn.execute("DELETE FROM events WHERE position > ?", (cut,))
    with open_store(f"sqlite:///{db}") as store:
        (report,) = verify(store)
        recorded = [
            r for r in store.read_stream("mission-m41") if r.event_type not in ("PolicyConfigured", "GoalAccepted")
        ]
        # and its decisions on the world's stream (the components its plans hold)
        recorded += [r for r in store.read_stream("world") if r.correlation_id == "m41" and not is_input(r.event_type)]
    assert any(r.event_type == "ComponentsReserved" for r in recorded)
    assert report.identical and not report.finished
    assert report.decisions == len(recorded)


def test_only_the_recorded_ticks_are_run_again(case_log):
    with open_store(f"sqlite:///{case_log}") as store:
        reports = verify(store)
        ticked = {
            m: [r.event for r in store.read_stream(f"mission-{m}") if r.event_type == "TreeTicked"]
            for m in ("m41", "m42")
        }
    assert all(r.identical for r in reports)
    for report in reports:
        ticks = ticked[report.mission_id]
        # Every tick of the mission is accounted for: recorded ones re-run, the rest counted.
        assert report.skipped_ticks + len(ticks) == ticks[-1].tick
        assert report.skipped_ticks > 0.9 * ticks[-1].tick


def _set_inputs_through(db, position: int, value: int) -> None:
    with sqlite3.connect(db) as conn:
        (payload,) = conn.execute("SELECT payload FROM events WHERE position = ?", (position,)).fetchone()
        data = json.loads(payload)
        data["inputs_through"] = value
        conn.execute("UPDATE events SET payload = ? WHERE position = ?", (json.dumps(data), position))


def test_a_tick_that_read_less_of_the_log_diverges_where_the_input_mattered(case_log, tmp_path):
    db = _copy(case_log, tmp_path)
    ended = _position(db, "ActionEnded", stream="robot-idmind", where=lambda p: p["action_id"] == "m41/a3")
    finished = _position(db, "ActionFinished", where=lambda p: p["action_id"] == "m41/a3")
    with sqlite3.connect(db) as conn:
        (tick,) = conn.execute(
            "SELECT min(position) FROM events WHERE event_type = 'TreeTicked' AND position > ?", (finished,)
        ).fetchone()
    _set_inputs_through(db, tick, ended - 1)  # as if that tick had not seen the robot's report yet
    with open_store(f"sqlite:///{db}") as store:
        (report,) = verify(store, "m41")
    d = report.divergence
    # Without the report the action still runs: the replay does not end it where the log does.
    assert d is not None and d.position == finished and d.actual_type != "ActionFinished"


def test_an_order_read_later_diverges_where_it_was_planned_in(case_log, tmp_path):
    db = _copy(case_log, tmp_path)
    order = _position(db, "OrderAdded", stream="mission-m42")
    with sqlite3.connect(db) as conn:
        (tick, _) = conn.execute(
            "SELECT position, payload FROM events WHERE event_type = 'TreeTicked' AND stream_id = 'mission-m42' "
            "AND position > ? ORDER BY position LIMIT 1",
            (order,),
        ).fetchone()
    _set_inputs_through(db, tick, order - 1)
    reports = _verify_all(db)
    d = reports[1].divergence
    # The mission halts its running action for the new order only once it has read the order.
    assert reports[0].identical and d is not None and d.position is not None and order < d.position <= tick
    # (its first decision then: the new plan's reservation, or the halt of the running action)
    assert (d.expected_type in ("ActionFinished", "ComponentsReserved") and d.actual_type != d.expected_type) or (
        d.actual_type is None
    )


def _verify_all(db):
    with open_store(f"sqlite:///{db}") as store:
        return verify(store)


@pytest.mark.parametrize("fork", [True, False], ids=["forked, sharing the records", "spawned, each reading"])
def test_verify_in_processes_gives_the_reports_of_one_process(case_log, fork):
    from orchestrator.replay.parallel import verify_in_processes

    with open_store(f"sqlite:///{case_log}") as store:
        alone = verify(store)
    together = verify_in_processes(f"sqlite:///{case_log}", 2, fork=fork)
    assert [r.mission_id for r in together] == ["m41", "m42"]
    assert together == alone and all(r.identical for r in together)


def test_verify_in_processes_stops_at_the_first_divergence_in_goal_order(case_log, tmp_path):
    from orchestrator.replay.parallel import verify_in_processes

    db = _copy(case_log, tmp_path)
    with sqlite3.connect(db) as conn:  # m41's first plan says it came from another problem
        (position, payload) = conn.execute(
            "SELECT position, payload FROM events WHERE event_type = 'PlanProduced' AND stream_id = 'mission-m41' "
            "ORDER BY position LIMIT 1"
        ).fetchone()
        data = json.loads(payload)
        data["input_hash"] = "0" * 64
        conn.execute("UPDATE events SET payload = ? WHERE position = ?", (json.dumps(data), position))
    for fork in (True, False):
        reports = verify_in_processes(f"sqlite:///{db}", 2, fork=fork)
        assert [r.mission_id for r in reports] == ["m41"] and not reports[0].identical


def test_a_mission_that_ran_out_of_sim_time_verifies_under_the_limit_it_recorded(tmp_path):
    """The limit is the mission's recorded policy, and it runs from the first tick: a worker that does not
    own the world starts its driver at a clock reading that may lie before the tick it first runs."""
    from orchestrator.events import PolicyConfigured
    from orchestrator.knowledge.bootstrap import ensure_world_loaded
    from orchestrator.runtime.lockstep import Lockstep
    from orchestrator.runtime.scripts import Script
    from orchestrator.runtime.world_host import WorldHost
    from sim.scenario import load_scenario

    case = case_4_1("short")
    policy = PolicyConfigured(max_sim_time=30.0)  # case 4.1 needs about 114 s
    with open_store(f"sqlite:///{tmp_path / 'log.db'}") as store:
        ensure_world_loaded(store)
        world = WorldHost.start(store, load_scenario(case.scenario), case.seed, pace=0.0, source=case.scenario)
        loop = Lockstep(store, world, tick_period=policy.tick_period, script=Script(case.inputs, case.responders))
        loop.run(until=lambda: loop.now > 5.0)
        driver = loop.start_mission(case.mission_id, case.robot, case.orders, policy)
        driver.started_at -= 0.35  # the clock it was started at, read a few ticks before its first
        loop.run()
        (aborted,) = [r for r in store.read_stream("mission-short") if r.event_type == "MissionAborted"]
        first = next(r for r in store.read_stream("mission-short") if r.event_type == "TreeTicked")
        assert aborted.payload["reason"] == "sim time limit 30 s reached"
        assert abs(aborted.sim_time - first.sim_time - 30.0) < 1e-6
        (report,) = verify(store, "short")
    assert report.identical, report.divergence.describe()
    assert report.finished
