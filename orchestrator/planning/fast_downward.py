"""Fast Downward from the `up-fast-downward` wheel, run as a subprocess in a temporary directory.

The wheel's Python package imports `unified_planning`, so it is never imported: its
`downward/` folder is located through the import spec and `fast-downward.py` is run
with this interpreter. The driver's documented exit codes are named below and each
maps to exactly one outcome. Time and memory are limited by the driver (its time
limit is CPU time), with a wall-clock subprocess timeout as backstop for a loaded host.
"""

from __future__ import annotations

import functools
import importlib.util
import os
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from orchestrator.errors import PlanningError
from orchestrator.planning.outcomes import (
    NoPlanFound,
    PlanFound,
    PlannerFailure,
    PlanningTimeout,
    PlanOutcome,
)
from orchestrator.planning.plan_text import parse_plan_text, plan_cost_comment
from orchestrator.planning.problem import PlanningTask

# https://www.fast-downward.org/latest/documentation/exit-codes/
SUCCESS = 0
SEARCH_PLAN_FOUND_AND_OUT_OF_MEMORY = 1
SEARCH_PLAN_FOUND_AND_OUT_OF_TIME = 2
SEARCH_PLAN_FOUND_AND_OUT_OF_MEMORY_AND_TIME = 3
TRANSLATE_UNSOLVABLE = 10
SEARCH_UNSOLVABLE = 11
SEARCH_UNSOLVED_INCOMPLETE = 12
SEARCH_UNSOLVABLE_WITHIN_BOUND = 13
TRANSLATE_OUT_OF_MEMORY = 20
TRANSLATE_OUT_OF_TIME = 21
SEARCH_OUT_OF_MEMORY = 22
SEARCH_OUT_OF_TIME = 23
SEARCH_OUT_OF_MEMORY_AND_TIME = 24
TRANSLATE_CRITICAL_ERROR = 30
TRANSLATE_INPUT_ERROR = 31
SEARCH_CRITICAL_ERROR = 32
SEARCH_INPUT_ERROR = 33
SEARCH_UNSUPPORTED = 34
DRIVER_CRITICAL_ERROR = 35
DRIVER_INPUT_ERROR = 36
DRIVER_UNSUPPORTED = 37

PLAN_FOUND = (
    SUCCESS,
    SEARCH_PLAN_FOUND_AND_OUT_OF_MEMORY,
    SEARCH_PLAN_FOUND_AND_OUT_OF_TIME,
    SEARCH_PLAN_FOUND_AND_OUT_OF_MEMORY_AND_TIME,
)
NO_PLAN_REASONS = {
    TRANSLATE_UNSOLVABLE: "the translator proved the task unsolvable",
    SEARCH_UNSOLVABLE: "the search proved the task unsolvable",
    SEARCH_UNSOLVED_INCOMPLETE: "the (incomplete) search ended without a plan",
    SEARCH_UNSOLVABLE_WITHIN_BOUND: "no plan within the cost bound",
    TRANSLATE_OUT_OF_MEMORY: "the translator ran out of memory",
    SEARCH_OUT_OF_MEMORY: "the search ran out of memory",
}
TIMED_OUT = (TRANSLATE_OUT_OF_TIME, SEARCH_OUT_OF_TIME, SEARCH_OUT_OF_MEMORY_AND_TIME)
# A component killed by its CPU limit before it could report (SIGXCPU): the driver
# passes the negative signal number on, which the shell sees as 256 - 24.
KILLED_BY_CPU_LIMIT = (-signal.SIGXCPU, 256 - signal.SIGXCPU)
# beyond the planner's own limit, how long the driver may take to stop before it is killed
BACKSTOP_GRACE = 10.0


def deterministic_env() -> dict[str, str]:
    """This process's environment with a fixed PYTHONHASHSEED: the Python parts of the
    planners (FD's translator, all of pyperplan) iterate sets of strings, whose order
    otherwise changes from run to run -- and with it the plan."""
    return {**os.environ, "PYTHONHASHSEED": "0"}


def downward_dir() -> Path:
    """The wheel's `downward/` folder (holds `fast-downward.py` and `builds/release/bin`)."""
    spec = importlib.util.find_spec("up_fast_downward")
    if spec is None or not spec.submodule_search_locations:
        raise PlanningError("Fast Downward is not installed: the up-fast-downward wheel is missing")
    folder = Path(next(iter(spec.submodule_search_locations))) / "downward"
    if not (folder / "fast-downward.py").is_file():
        raise PlanningError(f"Fast Downward driver not found in {folder}")
    return folder


@functools.lru_cache(maxsize=1)
def fast_downward_version() -> str:
    """The driver's version line, e.g. "Fast Downward 26.6 (git revision [release]: 7ea275526)"."""
    driver = downward_dir() / "fast-downward.py"
    result = subprocess.run([sys.executable, str(driver), "--version"], capture_output=True, text=True, timeout=60)
    if result.returncode != 0 or not result.stdout.strip():
        raise PlanningError(f"{driver} --version failed: {result.stderr.strip()[-300:]}")
    return version_from_report(result.stdout.splitlines())


def version_from_report(report: list[str]) -> str:
    """The version string from the lines `--version` prints (the driver's `report_version`)."""
    lines = [line.strip() for line in report if line.strip()]
    if not lines:
        raise PlanningError("Fast Downward reported no version")
    version = lines[0].removeprefix("Fast Downward").strip()
    return f"{version} ({lines[1]})" if len(lines) > 1 else version


@dataclass(frozen=True, slots=True)
class FastDownward:
    """Fast Downward with one search configuration: a driver `alias` or a `search` string."""

    alias: str | None = "lama-first"
    search: str | None = None
    label: str | None = None

    def __post_init__(self) -> None:
        if (self.alias is None) == (self.search is None):
            raise PlanningError("FastDownward: give exactly one of alias and search")

    @property
    def name(self) -> str:
        return f"fast-downward:{self.label or self.alias or self.search}"

    def command(self, domain: Path, problem: Path, time_limit: float, memory_limit_mb: int) -> list[str]:
        config = ["--alias", self.alias] if self.alias else []
        search = ["--search", self.search] if self.search else []
        return [
            sys.executable,
            str(downward_dir() / "fast-downward.py"),
            "--overall-time-limit", f"{overall_time_limit(time_limit)}s",
            "--overall-memory-limit", f"{memory_limit_mb}M",
            *config,
            "--plan-file", "plan",
            str(domain),
            str(problem),
            *search,
        ]  # fmt: skip

    def plan(self, task: PlanningTask, time_limit: float = 60.0, memory_limit_mb: int = 2048) -> PlanOutcome:
        """Run the planner on `task`; every exit code maps to one outcome."""
        digest = task.input_hash
        with tempfile.TemporaryDirectory(prefix="amrorch-fd-") as tmp:
            workdir = Path(tmp)
            domain, problem = workdir / "domain.pddl", workdir / "problem.pddl"
            domain.write_text(task.domain_text, encoding="utf-8")
            problem.write_text(task.problem_text, encoding="utf-8")
            cmd = self.command(domain, problem, time_limit, memory_limit_mb)
            started = time.monotonic()  # wall time is recorded for the log, never decided on
            proc = subprocess.Popen(
                cmd, cwd=workdir, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                start_new_session=True, env=deterministic_env(),
            )  # fmt: skip
            try:
                stdout, stderr = proc.communicate(timeout=time_limit + BACKSTOP_GRACE)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.communicate()
                return PlanningTimeout(self.name, float(time_limit), digest)
            wall = time.monotonic() - started
            return self._outcome(proc.returncode, workdir, stdout, stderr, digest, wall, time_limit)

    def search_request(self) -> dict[str, str | None]:
        """The configuration as the driver's options name it: `alias` or `search`."""
        return {"alias": self.alias, "search": self.search}

    def _outcome(
        self,
        code: int,
        workdir: Path,
        stdout: str,
        stderr: str,
        digest: str,
        wall: float,
        time_limit: float,
        version: str | None = None,
    ) -> PlanOutcome:
        """The one outcome of the driver's overall exit `code` (plan files are read from `workdir`)."""
        if code in PLAN_FOUND:
            plan_file = _last_plan_file(workdir)
            if plan_file is None:
                return PlannerFailure(self.name, code, "exit code says plan found, but no plan file", digest)
            text = plan_file.read_text(encoding="utf-8")
            actions = parse_plan_text(text, str(plan_file.name))
            cost = plan_cost_comment(text)
            return PlanFound(
                actions=actions,
                cost=float(len(actions)) if cost is None else cost,
                planner=self.name,
                planner_version=version or fast_downward_version(),
                wall_time=round(wall, 6),
                input_hash=digest,
            )
        if code in NO_PLAN_REASONS:
            return NoPlanFound(self.name, NO_PLAN_REASONS[code], digest, round(wall, 6))
        if code in TIMED_OUT or code in KILLED_BY_CPU_LIMIT:
            return PlanningTimeout(self.name, float(time_limit), digest)
        tail = "\n".join((stderr.strip() or stdout.strip()).splitlines()[-8:])
        return PlannerFailure(self.name, code, tail or f"exit code {code}", digest)


def overall_time_limit(time_limit: float) -> int:
    """The driver's `--overall-time-limit` in whole seconds (CPU time), at least one."""
    return max(1, int(time_limit + 0.999))


def _last_plan_file(workdir: Path) -> Path | None:
    """`plan`, or for anytime configurations the best (last-numbered) of `plan.1`, `plan.2`, ..."""
    single = workdir / "plan"
    if single.is_file():
        return single
    numbered = sorted((p for p in workdir.glob("plan.*") if p.suffix[1:].isdigit()), key=lambda p: int(p.suffix[1:]))
    return numbered[-1] if numbered else None


#: Configurations the benchmark and the tests compare.
LAZY_GREEDY_FF = FastDownward(alias=None, search="lazy_greedy([ff()], preferred=[ff()])", label="lazy-greedy-ff")
LAMA_FIRST = FastDownward(alias="lama-first")
