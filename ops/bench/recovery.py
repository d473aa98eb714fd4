"""Recovery latency in case study 4.1: from FailureDetected to the new plan's tree dispatched.

Runs case 4.1 N times (default 20) on fresh SQLite files and times, by wrapping
the mission's own functions from outside: the whole Replanning step, and within
it diagnosis, rule selection, the equivalent-task search (Listings 1-2 + the
OR-Tools model), planning (Fast Downward) and tree build (plan -> XML -> BT).
Also the whole case in fast-forward. One line per figure: median (p90).
Usage: python ops/bench/recovery.py [N]
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

from orchestrator.knowledge.rules import RecoveryRules
from orchestrator.log import configure_logging
from orchestrator.mission import adaptation, nodes
from orchestrator.runtime.cases import case_4_1, run_case
from orchestrator.store import open_store

TIMES: dict[str, list[float]] = defaultdict(list)
_current: dict[str, float] = {}
_inside: list[bool] = []
REPLANNING = "replanning (failure -> new tree dispatched)"


def timed(name: str, fn):
    """Wrap `fn`; parts count only while the Replanning step runs (not the initial plan)."""

    def wrapper(*args, **kwargs):
        if name != REPLANNING and not _inside:
            return fn(*args, **kwargs)
        if name == REPLANNING:
            _inside.append(True)
        start = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            _current[name] = _current.get(name, 0.0) + time.perf_counter() - start
            if name == REPLANNING:
                _inside.pop()

    return wrapper


def install() -> None:
    nodes.replanning_start = timed(REPLANNING, nodes.replanning_start)
    adaptation.diagnose = timed("  diagnosis", adaptation.diagnose)
    RecoveryRules.select = timed("  rule selection", RecoveryRules.select)
    adaptation.find_equivalent = timed("  optimisation (Listings 1-2 + MIP)", adaptation.find_equivalent)
    nodes.make_plan = timed("  planning (Fast Downward)", nodes.make_plan)
    nodes.plan_to_bt_xml = timed("  tree build (plan -> XML)", nodes.plan_to_bt_xml)
    nodes.load_root = timed("  tree build (XML -> BT)", nodes.load_root)


def main() -> None:
    configure_logging("warning")
    runs = int(sys.argv[1]) if len(sys.argv) > 1 else 20
    # Registered actions hold references to the node functions: wrap before any registry is built.
    install()
    whole: list[float] = []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(runs):
            with open_store(f"sqlite:///{Path(tmp) / f'r{i}.db'}") as store:
                _current.clear()
                start = time.perf_counter()
                result = run_case(case_4_1(f"bench-{i}"), store)
                whole.append(time.perf_counter() - start)
                assert result.outcome == "completed", result
                for name, value in _current.items():
                    TIMES[name].append(value)
    print(f"# case 4.1, {runs} runs; ms median (p90); the parts are those of the Replanning step")
    for name, values in sorted(TIMES.items(), key=lambda kv: kv[0] != REPLANNING):
        values = sorted(values)
        p90 = values[min(len(values) - 1, int(0.9 * len(values)))]
        print(f"{name}: {statistics.median(values) * 1000:.1f} ms ({p90 * 1000:.1f} ms)")
    print(
        f"whole case 4.1 in fast-forward (114 s of sim time): {statistics.median(whole):.2f} s wall "
        f"({max(whole):.2f} s max)"
    )


if __name__ == "__main__":
    main()
