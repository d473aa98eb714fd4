"""Recovery latency in case study 4.1: from FailureDetected to the new plan's tree dispatched.

Runs case 4.1 N times (default 20) per planner on fresh SQLite files, the planners
taking turns run by run so they share the machine's load: the mission's planner
(A*/h^max, then per-robot lama-first, in the resident Fast Downward) and the peer,
the same configurations through Fast Downward's driver (`fast-downward.py`, an
interpreter start for the driver and one for the translator per plan). Times, by
wrapping the mission's own functions from outside: the whole Replanning step, and
within it diagnosis, rule selection, the equivalent-task search (Listings 1-2 + the
OR-Tools model), planning and tree build (plan -> XML -> BT); planning's share of
the step; the whole case in fast-forward; the step's CPU time in all processes (what its wall
time comes to on an idle machine). Both planners must log the same plans.
One line per figure: `name: value unit`. Usage: python ops/bench/recovery.py [N]
"""

from __future__ import annotations

import resource
import statistics
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from figures import figure

from orchestrator.events import PlanProduced
from orchestrator.knowledge.rules import RecoveryRules
from orchestrator.log import configure_logging
from orchestrator.mission import adaptation, nodes
from orchestrator.planning import FastDownward, PerRobot, resident
from orchestrator.planning.fast_downward import LAMA_FIRST
from orchestrator.planning.tiered import OptimalFirst
from orchestrator.runtime.cases import case_4_1, run_case
from orchestrator.store import open_store

REPLANNING = "replanning"
PLANNING = "planning"
CPU = "replanning_cpu"
SERVER_CPU = "replanning_cpu_in_resident_server"
PLANNERS = {
    "resident": OptimalFirst(),  # what the mission runs
    "driver": OptimalFirst(
        optimal=FastDownward(alias=None, search="astar(hmax())", label="astar-hmax"), fallback=PerRobot(LAMA_FIRST)
    ),
}
TIMES: dict[str, dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
_current: dict[str, float] = {}
_inside: list[bool] = []


def timed(name: str, fn):
    """Wrap `fn`; parts count only while the Replanning step runs (not the initial plan).

    The step's CPU time counts this process, its waited-for children (the driver and
    its components) and the resident server's forks (they report theirs).
    """

    def wrapper(*args, **kwargs):
        if name != REPLANNING and not _inside:
            return fn(*args, **kwargs)
        if name == REPLANNING:
            _inside.append(True)
            cpu, server = _cpu(), _server_cpu[0]
        start = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            _current[name] = _current.get(name, 0.0) + time.perf_counter() - start
            if name == REPLANNING:
                _current[CPU] = _current.get(CPU, 0.0) + _cpu() - cpu
                _current[SERVER_CPU] = _current.get(SERVER_CPU, 0.0) + _server_cpu[0] - server
                _inside.pop()

    return wrapper


def _cpu() -> float:
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime + _server_cpu[0]


_server_cpu = [0.0]
_server_solve = resident.SERVER.solve


def _counting_solve(request, timeout):
    reply, version = _server_solve(request, timeout)
    _server_cpu[0] += reply.get("cpu_time", 0.0)
    return reply, version


def install() -> None:
    resident.SERVER.solve = _counting_solve  # type: ignore[method-assign]
    nodes.replanning_start = timed(REPLANNING, nodes.replanning_start)
    adaptation.diagnose = timed("diagnosis", adaptation.diagnose)
    RecoveryRules.select = timed("rule_selection", RecoveryRules.select)
    adaptation.find_equivalent = timed("optimisation", adaptation.find_equivalent)
    nodes.make_plan = timed(PLANNING, nodes.make_plan)
    nodes.plan_to_bt_xml = timed("tree_build_xml", nodes.plan_to_bt_xml)
    nodes.load_root = timed("tree_build_bt", nodes.load_root)


def _p90(values: list[float]) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(0.9 * len(ordered)))]


def main() -> None:
    configure_logging("warning")
    quick = "--quick" in sys.argv  # one run per planner
    runs = 1 if quick else int(sys.argv[1]) if len(sys.argv) > 1 else 20
    # Registered actions hold references to the node functions: wrap before any registry is built.
    install()
    whole: dict[str, list[float]] = defaultdict(list)
    plans: dict[str, set[tuple]] = defaultdict(set)
    with tempfile.TemporaryDirectory() as tmp:
        for label, planner in PLANNERS.items():  # one warm-up run each: imports, the resident server's start
            with open_store(f"sqlite:///{Path(tmp) / f'warm-{label}.db'}") as store:
                run_case(case_4_1(f"warm-{label}"), store, planner=planner)
        for i in range(runs):
            for label, planner in PLANNERS.items():
                with open_store(f"sqlite:///{Path(tmp) / f'{label}-{i}.db'}") as store:
                    _current.clear()
                    start = time.perf_counter()
                    result = run_case(case_4_1(f"bench-{i}"), store, planner=planner)
                    whole[label].append(time.perf_counter() - start)
                    assert result.outcome == "completed", result
                    for name, value in _current.items():
                        TIMES[label][name].append(value)
                    plans[label].add(
                        tuple(r.event.actions for r in store.read_all() if isinstance(r.event, PlanProduced))
                    )
    assert plans["resident"] == plans["driver"] and len(plans["resident"]) == 1, plans
    print(f"# case 4.1, {runs} runs per planner, taking turns; parts are those of the Replanning step")
    for label in PLANNERS:
        times = TIMES[label]
        for name in [REPLANNING, CPU, PLANNING, *sorted(set(times) - {REPLANNING, CPU, PLANNING})]:
            values = times[name]
            print(f"recovery.{label}.{name}.median: {statistics.median(values) * 1000:.1f} ms")
            print(f"recovery.{label}.{name}.p90: {_p90(values) * 1000:.1f} ms")
        share = statistics.median(p / r for p, r in zip(times[PLANNING], times[REPLANNING], strict=True))
        print(f"recovery.{label}.planning_share.median: {share * 100:.0f} %")
        print(f"recovery.{label}.whole_case_4_1.median: {statistics.median(whole[label]):.2f} s")
    speedup = statistics.median(TIMES["driver"][REPLANNING]) / statistics.median(TIMES["resident"][REPLANNING])
    print(f"recovery.resident_vs_driver.replanning: {speedup:.1f} x")
    figure(
        "recovery.failure_to_new_tree.median",
        statistics.median(TIMES["resident"][REPLANNING]) * 1000,
        "ms",
        note=f"FailureDetected -> new tree, the resident planner; a planner process per call: {speedup:.1f}x longer",
        at_most=100.0,
    )


if __name__ == "__main__":
    main()
