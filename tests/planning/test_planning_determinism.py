"""Planning decisions read no clock and no unseeded randomness; the adapters only record wall time."""

import re
from pathlib import Path

import pytest

import orchestrator.planning
from orchestrator.planning.manager import build_problem, solve
from orchestrator.planning.synthetic import synthetic_world

FORBIDDEN = re.compile(r"\btime\.(time|monotonic|perf_counter)\b|datetime\.now|\brandom\.|uuid4|import time\b")
# the planner adapters time their subprocess for the PlanProduced event's wall_time field
ADAPTERS = {"fast_downward.py", "pyperplan_planner.py", "resident.py"}


def test_planning_decision_modules_never_read_a_clock_or_randomness():
    root = Path(orchestrator.planning.__file__).parent
    offenders = [
        f"{p.name}:{i}"
        for p in sorted(root.glob("*.py"))
        if p.name not in ADAPTERS
        for i, line in enumerate(p.read_text().splitlines(), 1)
        if FORBIDDEN.search(line)
    ]
    assert offenders == []


def test_adapters_use_the_clock_only_for_wall_time():
    root = Path(orchestrator.planning.__file__).parent
    for name in sorted(ADAPTERS):
        uses = [line.strip() for line in (root / name).read_text().splitlines() if "time.monotonic" in line]
        assert all(line.startswith(("started = time.monotonic()", "wall = ")) for line in uses), uses


def test_synthetic_worlds_are_the_same_for_the_same_seed():
    assert synthetic_world(3, 10, 12, seed=5) == synthetic_world(3, 10, 12, seed=5)
    assert synthetic_world(3, 10, 12, seed=5) != synthetic_world(3, 10, 12, seed=6)


@pytest.mark.slow
def test_same_world_gives_the_same_plan_and_hash_with_the_default_planner():
    world = synthetic_world(3, 12, 15)
    first, second = solve(build_problem(world)), solve(build_problem(world))
    assert (first.actions, first.cost, first.input_hash) == (second.actions, second.cost, second.input_hash)
