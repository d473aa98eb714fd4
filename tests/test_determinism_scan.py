"""Decision code and the simulator take time, randomness and ids only from injected sources.

Scans the source for wall-clock reads, unseeded randomness and random ids. The
imperative shell (store envelope timestamps, the CLI, the service, planner wall
time for the record) is outside the scanned set or named in ALLOWED with why.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

SCANNED = [
    "orchestrator/events.py",
    "orchestrator/bt",
    "orchestrator/planning",
    "orchestrator/knowledge",
    "orchestrator/recovery",
    "orchestrator/mission",
    "orchestrator/replay.py",
    "sim",
]

_CLOCK_CALLS = {"time", "time_ns", "monotonic", "perf_counter", "sleep"}
_DATE_CALLS = {"now", "utcnow", "today"}
_NUMPY_GLOBAL = {"rand", "randn", "randint", "random", "choice", "shuffle", "seed", "uniform", "normal", "permutation"}


def offences_in(source: str) -> list[tuple[int, str, str]]:
    """(line, kind, what) for every wall-clock read, global RNG use or random id in `source`.

    Works on the syntax tree, so docstrings and comments that name these are fine.
    """
    found: list[tuple[int, str, str]] = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name):
            owner, attr = node.value.id, node.attr
            if owner == "time" and attr in _CLOCK_CALLS:
                found.append((node.lineno, "wall clock", f"time.{attr}"))
            elif owner in ("datetime", "date") and attr in _DATE_CALLS:
                found.append((node.lineno, "wall clock", f"{owner}.{attr}"))
            elif owner == "random":
                found.append((node.lineno, "stdlib random", f"random.{attr}"))
            elif owner == "uuid" and attr in ("uuid1", "uuid4"):
                found.append((node.lineno, "random ids", f"uuid.{attr}"))
        elif (
            isinstance(node, ast.Attribute)
            and isinstance(node.value, ast.Attribute)
            and node.value.attr == "random"
            and isinstance(node.value.value, ast.Name)
            and node.value.value.id in ("np", "numpy")
            and node.attr in _NUMPY_GLOBAL
        ):
            found.append((node.lineno, "numpy global RNG", f"np.random.{node.attr}"))
        elif isinstance(node, ast.Import) and any(a.name == "random" for a in node.names):
            found.append((node.lineno, "stdlib random", "import random"))
        elif isinstance(node, ast.ImportFrom) and node.module in ("random", "uuid"):
            names = {a.name for a in node.names}
            if node.module == "random":
                found.append((node.lineno, "stdlib random", f"from random import {', '.join(sorted(names))}"))
            elif names & {"uuid1", "uuid4"}:
                found.append((node.lineno, "random ids", "from uuid import uuid4"))
    return found


# path -> kinds allowed there, with the reason.
ALLOWED: dict[str, set[str]] = {
    # Records how long the external planner ran (a PlanProduced field); never decides anything.
    "orchestrator/planning/fast_downward.py": {"wall clock"},
    "orchestrator/planning/pyperplan_planner.py": {"wall clock"},
    "orchestrator/planning/resident.py": {"wall clock"},
    "orchestrator/planning/planners.py": {"wall clock"},
    # Benchmark/test world generator: a `random.Random(seed)` instance, never the global RNG.
    "orchestrator/planning/synthetic.py": {"stdlib random"},
    # Reports how long a mission run took in wall seconds (MissionResult); decides nothing.
    "orchestrator/mission/runner.py": {"wall clock"},
    # The `sim` CLI's paced mode paces the sim clock against real time (imperative shell).
    "sim/commands.py": {"wall clock"},
    # SPARQL endpoint query time limits are service behaviour, not decisions.
    "orchestrator/knowledge/endpoint.py": {"wall clock"},
    "orchestrator/knowledge/commands.py": {"wall clock"},
}


def _files() -> list[Path]:
    files: list[Path] = []
    for entry in SCANNED:
        path = ROOT / entry
        if path.is_dir():
            files.extend(sorted(path.rglob("*.py")))
        elif path.exists():
            files.append(path)
    return files


def test_scanned_code_takes_time_randomness_and_ids_from_injected_sources():
    offences = []
    for path in _files():
        rel = path.relative_to(ROOT).as_posix()
        allowed = ALLOWED.get(rel, set())
        for line, kind, what in offences_in(path.read_text()):
            if kind not in allowed:
                offences.append(f"{rel}:{line}: {kind}: {what}")
    assert not offences, "non-deterministic sources in decision code:\n" + "\n".join(offences)


def test_the_scan_catches_what_it_is_meant_to():
    samples = {
        "wall clock": ["t = time.time()", "datetime.now(tz)", "time.sleep(1)"],
        "stdlib random": ["import random", "x = random.random()", "from random import Random"],
        "numpy global RNG": ["np.random.rand(3)"],
        "random ids": ["uuid.uuid4()", "from uuid import uuid4"],
    }
    for kind, lines in samples.items():
        for line in lines:
            assert [k for _, k, _ in offences_in(line)] == [kind], (kind, line)
    assert not offences_in("rng = np.random.default_rng(seed)\nx = rng.random()")
    assert not offences_in('"""Pass time.monotonic from the CLI."""')
