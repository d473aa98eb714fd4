"""The same seed gives the same log whatever kernels the CPU offers: both case studies re-run in
subprocesses under several OpenBLAS kernels and with numpy's CPU-dispatched loops switched off,
and every run must log exactly the committed golden file.

The simulator and the decisions use only IEEE-exact arithmetic (`orchestrator/fmath.py`, DESIGN
"Determinism contract"); this is the proof on one machine. A failure prints which
environment produced which log, so the culprit kernel is named.
"""

from __future__ import annotations

import hashlib
import os
import platform
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from tests.golden.goldens import CASES, golden_path

ROOT = Path(__file__).resolve().parents[2]

# OpenBLAS kernels that exist for this architecture (an unknown name makes OpenBLAS fall back).
_CORETYPES = {
    "x86_64": ("Prescott", "Haswell", "SkylakeX", "Zen"),
    "aarch64": ("ARMV8", "CORTEXA57", "NEOVERSEN1"),
}


def _dispatched_features_found() -> list[str]:
    """numpy's dispatch targets above its baseline that this CPU has (what NPY_DISABLE_CPU_FEATURES can turn off)."""
    from numpy._core import _multiarray_umath as umath

    return [f for f in umath.__cpu_dispatch__ if umath.__cpu_features__.get(f)]


def environments() -> dict[str, dict[str, str]]:
    envs: dict[str, dict[str, str]] = {"default": {}}
    for core in _CORETYPES.get(platform.machine(), ()):
        envs[f"OPENBLAS_CORETYPE={core}"] = {"OPENBLAS_CORETYPE": core}
    features = _dispatched_features_found()
    if features:
        envs[f"NPY_DISABLE_CPU_FEATURES={' '.join(features)}"] = {"NPY_DISABLE_CPU_FEATURES": " ".join(features)}
        envs["both"] = {"OPENBLAS_CORETYPE": _CORETYPES.get(platform.machine(), ("",))[0],
                        "NPY_DISABLE_CPU_FEATURES": " ".join(features)}  # fmt: skip
    return envs


def _hashes(extra: dict[str, str]) -> dict[str, str]:
    env = {**os.environ, **extra, "PYTHONPATH": str(ROOT)}
    result = subprocess.run(
        [sys.executable, "-m", "tests.golden.regenerate", "--hash", *CASES],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    return dict(line.split() for line in result.stdout.splitlines() if line.strip())


@pytest.mark.slow
def test_both_case_studies_log_the_golden_files_under_every_cpu_kernel():
    golden = {name: hashlib.sha256(golden_path(name).read_bytes()).hexdigest() for name in CASES}
    envs = environments()
    assert len(envs) >= 2, "no other kernel to compare against on this machine"
    with ThreadPoolExecutor(max_workers=2) as pool:
        runs = dict(zip(envs, pool.map(_hashes, envs.values())))
    wrong = [
        f"{env}: {name} logs {digest[:12]}, the golden file is {golden[name][:12]}"
        for env, digests in runs.items()
        for name, digest in digests.items()
        if digest != golden[name]
    ]
    assert not wrong, "re-runs differ from the golden logs:\n" + "\n".join(wrong)
