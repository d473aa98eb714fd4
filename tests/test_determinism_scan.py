"""Decision code and the simulator take time, randomness and ids only from injected sources.

Scans the source for wall-clock reads, unseeded randomness and random ids. The
imperative shell (store envelope timestamps, the CLI, the service, planner wall
time for the record) is outside the scanned set or named in ALLOWED with why.
"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

SCANNED = [
    "orchestrator/events.py",
    "orchestrator/bt",
    "orchestrator/planning",
    "orchestrator/knowledge",
    "orchestrator/recovery",
    "orchestrator/mission.py",
    "orchestrator/replay.py",
    "sim",
]

FORBIDDEN = {
    "wall clock": re.compile(
        r"\btime\.(time|time_ns|monotonic|perf_counter|sleep)\b|\bdatetime\.(now|utcnow|today)\b"
        r"|\bdate\.today\b"
    ),
    "stdlib random": re.compile(r"(?<![\w.])random\.\w+|^\s*(import random|from random import)", re.M),
    "numpy global RNG": re.compile(
        r"\bnp\.random\.(rand|randn|randint|random|choice|shuffle|seed|uniform|normal|permutation)\("
    ),
    "random ids": re.compile(r"\buuid[14]\b"),
}

# path -> kinds allowed there, with the reason.
ALLOWED: dict[str, set[str]] = {
    # Records how long the external planner ran (a PlanProduced field); never decides anything.
    "orchestrator/planning/fast_downward.py": {"wall clock"},
    "orchestrator/planning/pyperplan_planner.py": {"wall clock"},
    "orchestrator/planning/planners.py": {"wall clock"},
    # Benchmark/test world generator: a `random.Random(seed)` instance, never the global RNG.
    "orchestrator/planning/synthetic.py": {"stdlib random"},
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
        for number, line in enumerate(path.read_text().splitlines(), start=1):
            code = line.split("#", 1)[0]
            for kind, pattern in FORBIDDEN.items():
                if kind not in allowed and pattern.search(code):
                    offences.append(f"{rel}:{number}: {kind}: {line.strip()}")
    assert not offences, "non-deterministic sources in decision code:\n" + "\n".join(offences)


def test_the_scan_catches_what_it_is_meant_to():
    samples = {
        "wall clock": ["t = time.time()", "datetime.now(tz)", "time.sleep(1)"],
        "stdlib random": ["import random", "x = random.random()"],
        "numpy global RNG": ["np.random.rand(3)"],
        "random ids": ["uuid.uuid4()"],
    }
    for kind, lines in samples.items():
        for line in lines:
            assert FORBIDDEN[kind].search(line), (kind, line)
    assert not FORBIDDEN["stdlib random"].search("rng = np.random.default_rng(seed)")
    assert not FORBIDDEN["stdlib random"].search("rng.random()")
