"""pyperplan, the pure-Python fallback planner, run as a subprocess with time and memory limits.

pyperplan reads STRIPS with types only, so it gets a STRIPS projection of the task
written by the `pddl` library: no action costs, no metric, no quantified
precondition. That projection is exact only when the problem has no `must-precede`
facts (no HighPriority/LowPriority mix); otherwise pyperplan declines with
NoPlanFound saying why. It does not search for the cheapest plan.
"""

from __future__ import annotations

import importlib.metadata
import os
import resource
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from pddl.action import Action
from pddl.core import Domain, Problem
from pddl.formatter import domain_to_string, problem_to_string
from pddl.logic.base import And, Formula, QuantifiedCondition
from pddl.logic.functions import FunctionExpression, Increase
from pddl.logic.predicates import Predicate
from pddl.requirements import Requirements

from orchestrator.planning.fast_downward import deterministic_env
from orchestrator.planning.outcomes import NoPlanFound, PlanFound, PlannerFailure, PlanningTimeout, PlanOutcome
from orchestrator.planning.pddl_check import parse_task
from orchestrator.planning.plan_text import parse_plan_text
from orchestrator.planning.problem import PlanningTask
from orchestrator.planning.validate import check_plan

SEARCHES = ("astar", "wastar", "gbf", "bfs", "ehs", "ids", "sat")
HEURISTICS = ("hadd", "hff", "hmax", "hsa", "lmcut", "blind", "landmark")


@dataclass(frozen=True, slots=True)
class Pyperplan:
    """pyperplan with one search (`-s`) and heuristic (`-H`)."""

    search: str = "gbf"
    heuristic: str = "hff"

    @property
    def name(self) -> str:
        return f"pyperplan:{self.search}-{self.heuristic}"

    def plan(self, task: PlanningTask, time_limit: float = 60.0, memory_limit_mb: int = 2048) -> PlanOutcome:
        """Solve the STRIPS projection of `task`; the plan's cost is that of the full task."""
        digest = task.input_hash
        parsed = parse_task(task.domain_text, task.domain_file, task.problem_text, task.problem_file)
        if any(isinstance(f, Predicate) and f.name == "must-precede" for f in parsed.problem.init):
            return NoPlanFound(
                self.name,
                "pyperplan reads STRIPS only; this problem orders deliveries by priority "
                "(must-precede needs a quantified precondition): use Fast Downward",
                digest,
            )
        with tempfile.TemporaryDirectory(prefix="amrorch-pyperplan-") as tmp:
            workdir = Path(tmp)
            domain, problem = workdir / "domain.pddl", workdir / "problem.pddl"
            domain.write_text(domain_to_string(strips_domain(parsed.domain)), encoding="utf-8")
            problem.write_text(problem_to_string(strips_problem(parsed.problem)), encoding="utf-8")
            cmd = [
                sys.executable, "-m", "pyperplan", "-l", "warning",
                "-s", self.search, "-H", self.heuristic, str(domain), str(problem),
            ]  # fmt: skip
            started = time.monotonic()  # recorded for the log, never decided on
            limit = memory_limit_mb * 1024 * 1024
            proc = subprocess.Popen(
                cmd, cwd=workdir, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                start_new_session=True, env=deterministic_env(),
                preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_AS, (limit, limit)),
            )  # fmt: skip
            try:
                stdout, stderr = proc.communicate(timeout=time_limit)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.communicate()
                return PlanningTimeout(self.name, float(time_limit), digest)
            wall = round(time.monotonic() - started, 6)
            solution = workdir / "problem.pddl.soln"
            if proc.returncode != 0 and "MemoryError" in stderr:
                reason = f"pyperplan ran out of memory (limit {memory_limit_mb} MB)"
                return NoPlanFound(self.name, reason, digest, wall)
            if proc.returncode != 0:
                tail = "\n".join((stderr.strip() or stdout.strip()).splitlines()[-8:])
                return PlannerFailure(self.name, proc.returncode, tail, digest)
            if not solution.is_file():
                return NoPlanFound(self.name, "pyperplan's search ended without a plan", digest, wall)
            actions = parse_plan_text(solution.read_text(encoding="utf-8"), solution.name)
        check = check_plan(parsed.domain, parsed.problem, actions)
        if not check.valid:
            return PlannerFailure(self.name, 0, f"pyperplan returned an invalid plan: {check.error}", digest)
        return PlanFound(actions, check.cost, self.name, pyperplan_version(), wall, digest)


def pyperplan_version() -> str:
    return importlib.metadata.version("pyperplan")


def strips_domain(domain: Domain) -> Domain:
    """`domain` without costs, functions and quantified preconditions (those become true)."""
    actions = [
        Action(a.name, a.parameters, precondition=_strip_condition(a.precondition), effect=_strip_effect(a.effect))
        for a in domain.actions
    ]
    return Domain(
        domain.name,
        requirements={Requirements.STRIPS, Requirements.TYPING},
        types=dict(domain.types),
        constants=domain.constants,
        predicates=domain.predicates,
        actions=actions,
    )


def strips_problem(problem: Problem) -> Problem:
    """`problem` without numeric facts, metric and requirements (pyperplan rejects the latter)."""
    return Problem(
        problem.name,
        domain_name=problem.domain_name,
        objects=problem.objects,
        init=[f for f in problem.init if isinstance(f, Predicate)],
        goal=problem.goal,
    )


def _strip_condition(formula: Formula | None) -> Formula | None:
    if isinstance(formula, And):
        kept = [op for op in formula.operands if not isinstance(op, QuantifiedCondition)]
        return And(*kept) if len(kept) != 1 else kept[0]
    return formula


def _strip_effect(formula: Formula | None) -> Formula | None:
    if isinstance(formula, And):
        kept = [op for op in formula.operands if not isinstance(op, (Increase, FunctionExpression))]
        return And(*kept) if len(kept) != 1 else kept[0]
    return formula
