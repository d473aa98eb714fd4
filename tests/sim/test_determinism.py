import ast
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from sim.driver import ScriptDriver
from tests.sim.simkit import lab_adapter

SIM = Path(__file__).resolve().parents[2] / "sim"


def lab_trace(seed, name="lab"):
    adapter = lab_adapter(name, seed=seed, trace=True)
    ScriptDriver(adapter, adapter.fleet.scenario.scripts).run(900.0)
    return adapter.fleet.trace.dumps()


def operator_times(trace_text):
    return re.findall(r'"action":"wait_until_(?:loading|unload)".*?"duration":([0-9.]+)', trace_text)


def test_same_seed_and_scenario_give_a_byte_identical_trace():
    first, second = lab_trace(7), lab_trace(7)
    assert first == second
    assert '"action":"dock"' in first and '"status":"SUCCESS"' in first


def test_different_seeds_give_different_operator_timings():
    times = {tuple(operator_times(lab_trace(seed))) for seed in (1, 2, 3)}
    assert len(times) == 3 and all(len(t) == 2 for t in times)


def _wall_clock_uses(tree: ast.AST) -> list[int]:
    lines = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name.split(".")[0] for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            names = [(node.module or "").split(".")[0]]
        elif isinstance(node, ast.Attribute) and node.attr in ("now", "utcnow", "today"):
            value = node.value
            names = [value.id if isinstance(value, ast.Name) else getattr(value, "attr", "")]
        else:
            continue
        if any(n in ("time", "random", "uuid", "datetime", "secrets") for n in names):
            lines.append(node.lineno)
    return lines


def test_sim_never_reads_the_wall_clock_or_unseeded_randomness():
    offenders = [
        f"{p.name}:{n}"
        for p in sorted(SIM.glob("*.py"))
        for n in _wall_clock_uses(ast.parse(p.read_text(encoding="utf-8")))
    ]
    assert offenders == []
    assert _wall_clock_uses(ast.parse("import time\nfrom uuid import uuid4\nx = datetime.now()")) == [1, 2, 3]


@pytest.mark.slow
def test_trace_is_identical_across_processes_with_different_hash_seeds(tmp_path):
    outputs = []
    for hash_seed in ("1", "2"):
        out = tmp_path / f"t{hash_seed}.jsonl"
        env = {**os.environ, "PYTHONHASHSEED": hash_seed}
        subprocess.run(
            [
                sys.executable,
                "-c",
                "from orchestrator.cli import main; main()",
                "sim",
                "run",
                "case_4_2",
                "--seed",
                "4",
                "-o",
                str(out),
            ],
            check=True,
            env=env,
            capture_output=True,
        )
        outputs.append(out.read_bytes())
    assert outputs[0] == outputs[1] and b"PathPlanningProblem" in outputs[0]
