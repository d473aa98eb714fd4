"""Schemathesis over the live OpenAPI document of a real daemon: every check, bounded examples, a fixed seed."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import httpx
import pytest

from tests.service.conftest import start_daemon

CONFIG = Path(__file__).with_name("schemathesis.toml")
SEED = 20261216
EXAMPLES = 20


def run_schemathesis(base_url: str, report_dir: Path, *, examples: int = EXAMPLES, seed: int = SEED):
    """`schemathesis run` against `base_url`: (exit code, cases run, output)."""
    command = [
        str(Path(sys.executable).parent / "schemathesis"),
        "--config-file",
        str(CONFIG),
        "run",
        f"{base_url}/openapi.json",
        "--checks",
        "all",
        "--max-examples",
        str(examples),
        "--seed",
        str(seed),
        "--workers",
        "1",
        "--request-timeout",
        "30",
        "--report",
        "junit",
        "--report-dir",
        str(report_dir),
    ]
    result = subprocess.run(command, capture_output=True, text=True, timeout=900, cwd=report_dir)
    output = result.stdout + result.stderr
    cases = re.search(r"(\d+) generated", output)
    return result.returncode, int(cases.group(1)) if cases else 0, output


@pytest.mark.slow
def test_schemathesis_finds_nothing_in_the_api(tmp_path):
    daemon, thread = start_daemon(f"sqlite:///{tmp_path / 'log.db'}", **{"workers.count": 0})
    try:
        url = f"http://127.0.0.1:{daemon.port}"
        assert httpx.get(f"{url}/sparql", params={"query": "ASK {}"}, timeout=120).status_code == 200
        code, cases, output = run_schemathesis(url, tmp_path)
    finally:
        daemon.shutdown()
        thread.join(60)
    assert code == 0, output[-6000:]
    assert cases >= 300, output[-3000:]
    assert re.search(rf"{cases} generated, {cases} passed", output), output[-3000:]
