"""The resident Fast Downward answers exactly as the driver does, whatever it solved before."""

import os
import signal
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace
from pathlib import Path

import pytest

from orchestrator.planning import fast_downward as fd
from orchestrator.planning.fast_downward import LAMA_FIRST, FastDownward, deterministic_env, fast_downward_version
from orchestrator.planning.manager import build_problem, solve
from orchestrator.planning.outcomes import NoPlanFound, PlanFound, PlannerFailure, PlanningTimeout
from orchestrator.planning.problem import ROADS, PlanningTask
from orchestrator.planning.resident import SERVER, ResidentFastDownward
from orchestrator.planning.synthetic import synthetic_world
from tests.planning.planning_lab import case_4_1, case_4_1_replanned, case_4_2, closed_warehouse_1

ASTAR_HMAX = FastDownward(alias=None, search="astar(hmax())", label="astar-hmax")
WORLDS = {
    "case_4_1": case_4_1,
    "case_4_1_replanned": case_4_1_replanned,
    "case_4_2": case_4_2,
    "unreachable_box": lambda: closed_warehouse_1(case_4_1()),
    "synthetic_2_4_8": lambda: synthetic_world(2, 4, 8),
    "synthetic_3_6_10": lambda: synthetic_world(3, 6, 10, seed=11),
}


def _comparable(outcome):
    """Everything an outcome records but the wall time."""
    if isinstance(outcome, PlanFound | NoPlanFound):
        return replace(outcome, wall_time=0.0)
    return outcome


CASES = [(world, config) for world in WORLDS for config in (ASTAR_HMAX, LAMA_FIRST)]
CASES.remove(("synthetic_3_6_10", ASTAR_HMAX))  # a minute of optimal search, twice


@pytest.mark.parametrize(("world", "config"), CASES, ids=[f"{w}-{c.name}" for w, c in CASES])
def test_resident_outcome_is_the_drivers(world, config):
    task = build_problem(WORLDS[world]())
    resident = ResidentFastDownward(config).plan(task)
    assert _comparable(resident) == _comparable(config.plan(task))
    assert resident.planner == config.name


def _translate_with_the_driver(task: PlanningTask, folder: Path) -> bytes:
    """output.sas as `fast-downward.py` writes it (the driver keeps it when told the file's name)."""
    (folder / "d.pddl").write_text(task.domain_text)
    (folder / "p.pddl").write_text(task.problem_text)
    driver = fd.downward_dir() / "fast-downward.py"
    cmd = [sys.executable, str(driver), "--sas-file", "driver.sas", "--translate", "d.pddl", "p.pddl"]
    subprocess.run(cmd, cwd=folder, env=deterministic_env(), check=True, capture_output=True)
    return (folder / "driver.sas").read_bytes()


def _translate_resident(task: PlanningTask, folder: Path) -> bytes:
    """output.sas as a fork of the resident server writes it."""
    folder.mkdir()
    (folder / "d.pddl").write_text(task.domain_text)
    (folder / "p.pddl").write_text(task.problem_text)
    request = {
        "workdir": str(folder),
        "domain": str(folder / "d.pddl"),
        "problem": str(folder / "p.pddl"),
        "alias": None,
        "search": "astar(blind(), bound=0)",  # translate, then stop at once
        "time_limit": 60,
        "memory_limit": 2 << 30,
    }
    reply, _ = SERVER.solve(request, 70)
    assert reply["exit_code"] == fd.SEARCH_UNSOLVABLE_WITHIN_BOUND, reply
    return (folder / "output.sas").read_bytes()


def test_the_translated_task_is_byte_identical_to_the_drivers_whatever_came_before(tmp_path):
    first = build_problem(case_4_1())
    others = [build_problem(WORLDS[name]()) for name in ("case_4_2", "synthetic_3_6_10", "unreachable_box")]
    driver = _translate_with_the_driver(first, tmp_path)
    before = _translate_resident(first, tmp_path / "before")
    for i, other in enumerate(others):
        _translate_resident(other, tmp_path / f"other_{i}")
    after = _translate_resident(first, tmp_path / "after")
    SERVER.stop()  # a fresh server, too
    fresh = _translate_resident(first, tmp_path / "fresh")
    assert driver == before == after == fresh


def test_the_server_reports_the_drivers_version():
    task = build_problem(case_4_1())
    outcome = ResidentFastDownward(LAMA_FIRST).plan(task)
    assert outcome.planner_version == fast_downward_version()


def test_concurrent_tasks_each_get_their_own_answer():
    tasks = [
        build_problem(WORLDS[name]()) for name in ("case_4_1", "case_4_2", "synthetic_2_4_8", "case_4_1_replanned")
    ]
    planner = ResidentFastDownward(LAMA_FIRST)
    alone = [_comparable(planner.plan(task)) for task in tasks]
    with ThreadPoolExecutor(max_workers=4) as pool:
        together = list(pool.map(lambda task: _comparable(planner.plan(task)), tasks * 2))
    assert together == alone * 2


def test_a_killed_server_is_replaced_on_the_next_task():
    task = build_problem(case_4_1())
    planner = ResidentFastDownward(ASTAR_HMAX)
    first = planner.plan(task)
    pid, folder = SERVER.pid, SERVER.folder
    assert pid is not None and folder is not None and folder.is_dir()
    os.kill(pid, signal.SIGKILL)
    again = planner.plan(task)
    assert isinstance(again, PlanFound) and again.actions == first.actions
    assert SERVER.pid not in (None, pid)
    assert not folder.exists()  # the killed server's socket and log are removed for it


def test_a_stopped_server_starts_again():
    task = build_problem(case_4_1())
    planner = ResidentFastDownward(LAMA_FIRST)
    planner.plan(task)
    folder = SERVER.folder
    SERVER.stop()
    assert SERVER.pid is None and folder is not None and not folder.exists()
    assert isinstance(planner.plan(task), PlanFound)
    assert SERVER.pid is not None


@pytest.mark.parametrize(
    ("config", "code"),
    [
        (FastDownward(alias=None, search="no_such_search()", label="bad"), fd.SEARCH_INPUT_ERROR),
        (FastDownward(alias="no-such-alias"), fd.DRIVER_INPUT_ERROR),
    ],
)
def test_bad_configurations_fail_with_the_drivers_exit_code(config, code):
    outcome = ResidentFastDownward(config).plan(build_problem(case_4_1()))
    assert isinstance(outcome, PlannerFailure) and outcome.exit_code == code
    assert outcome.detail


def test_translator_input_error_keeps_its_exit_code():
    task = build_problem(case_4_1())
    bad = replace(task, domain_text=task.domain_text.replace(":action-costs", ":action-costs :numeric-fluents"))
    outcome = ResidentFastDownward(LAMA_FIRST).plan(bad)
    assert isinstance(outcome, PlannerFailure) and outcome.exit_code == fd.TRANSLATE_INPUT_ERROR
    assert "numeric-fluents" in outcome.detail


def test_a_portfolio_alias_is_run_by_the_driver():
    task = build_problem(case_4_1())
    portfolio = FastDownward(alias="seq-opt-fdss-1")  # an optimal portfolio stops at its first plan
    outcome = ResidentFastDownward(portfolio).plan(task, time_limit=20)
    assert isinstance(outcome, PlanFound) and outcome.cost == 167.0
    assert _comparable(outcome) == _comparable(portfolio.plan(task, time_limit=20))


@pytest.mark.slow
def test_memory_limit_ends_the_task_as_the_driver_does():
    task = build_problem(synthetic_world(5, 50, 50), moves=ROADS)
    resident = ResidentFastDownward(LAMA_FIRST).plan(task, time_limit=30, memory_limit_mb=60)
    assert isinstance(resident, NoPlanFound) and resident.reason == "the translator ran out of memory"
    assert _comparable(resident) == replace(_comparable(LAMA_FIRST.plan(task, 30, 60)), wall_time=0.0)


@pytest.mark.slow
def test_hard_task_times_out_at_the_cpu_limit():
    task = build_problem(synthetic_world(5, 50, 50), moves=ROADS)
    outcome = ResidentFastDownward(LAMA_FIRST).plan(task, time_limit=2)
    assert outcome == PlanningTimeout("fast-downward:lama-first", 2.0, task.input_hash)


def test_solve_checks_the_resident_plan_like_any_other(world_4_1_replanned):
    outcome = solve(build_problem(world_4_1_replanned), ResidentFastDownward(ASTAR_HMAX))
    assert isinstance(outcome, PlanFound) and outcome.cost == 108.0


def test_planner_leaves_no_temporary_directory(world_4_1, tmp_path, monkeypatch):
    planner = ResidentFastDownward(LAMA_FIRST)
    planner.plan(build_problem(world_4_1))  # the server (and its folder) exist before the check
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", None)
    assert isinstance(planner.plan(build_problem(world_4_1)), PlanFound)
    assert list(tmp_path.iterdir()) == []
