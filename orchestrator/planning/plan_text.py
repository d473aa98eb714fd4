"""Read a planner's plan file ("(name arg ...)" lines, ";" comments) with the `pddl` plan parser.

Returns (name, arg, ...) tuples, lowercase; it does not check the plan (see `validate.py`).
"""

from __future__ import annotations

import functools
import re

import lark
from pddl.parser.plan import PlanParser

from orchestrator.errors import PlanningError

_COST = re.compile(r";\s*cost\s*=\s*(\d+(?:\.\d+)?)")


# Building the parser compiles the library's Lark grammar (~0.05-0.15 s, most of a small
# replan), so one is reused; a failed parse may leave its transformer half-way: rebuilt then.
@functools.cache
def _plan_parser() -> PlanParser:
    return PlanParser()


def parse_plan_text(text: str, source: str) -> tuple[tuple[str, ...], ...]:
    """The plan's actions; PlanningError naming `source` and line when the text is not a plan."""
    body = "\n".join(line for line in text.splitlines() if not line.lstrip().startswith(";"))
    if not body.strip():
        return ()
    try:
        plan = _plan_parser()(body)
    except lark.exceptions.LarkError as exc:
        _plan_parser.cache_clear()
        line = getattr(exc, "line", "?")
        raise PlanningError(f"{source}:{line}: not a plan: {str(exc).splitlines()[0]}") from None
    return tuple((str(name).lower(), *(str(term.name).lower() for term in terms)) for name, terms in plan.actions)


def plan_cost_comment(text: str) -> float | None:
    """The cost a Fast Downward plan file states in its "; cost = N" line, if any."""
    match = _COST.search(text)
    return float(match.group(1)) if match else None
