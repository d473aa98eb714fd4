"""Parse and check PDDL domain and problem text with the `pddl` library.

Library exceptions become PlanningError naming the file, line and column. The
library reads `:action-costs` with a static cost function such as
`(road-length ?a ?b)` as a numeric fluent (AI-Planning/pddl `_check_total_cost`),
while Fast Downward rejects `:numeric-fluents`; so, for the check only, that
requirement is added on the same line -- line numbers stay those of the file.
It also checks what the library leaves out: the problem's predicates exist in the
domain with the right arity and its objects have domain types.
"""

from __future__ import annotations

import functools
import re
from dataclasses import dataclass

import lark
from pddl.core import Domain, Problem
from pddl.exceptions import PDDLError
from pddl.logic.base import And, Formula, Imply, Not, Or, QuantifiedCondition
from pddl.logic.predicates import Predicate
from pddl.parser.domain import DomainParser
from pddl.parser.problem import ProblemParser

from orchestrator.errors import PlanningError

_ACTION_COSTS = re.compile(r":action-costs\b")


@dataclass(frozen=True, slots=True)
class ParsedTask:
    domain: Domain
    problem: Problem


# Building a parser compiles the library's Lark grammar (~0.15 s), so one of each is
# reused; a failed parse leaves the library's transformer half-way, so it is rebuilt.
@functools.cache
def _domain_parser() -> DomainParser:
    return DomainParser()


@functools.cache
def _problem_parser() -> ProblemParser:
    return ProblemParser()


@functools.lru_cache(maxsize=8)
def parse_domain(text: str, file: str) -> Domain:
    """The domain object; PlanningError naming `file`, line and column on bad PDDL."""
    checked_text = _ACTION_COSTS.sub(":action-costs :numeric-fluents", text, count=1)
    domain = _parse(_domain_parser(), checked_text, file, "domain")
    _check_action_predicates(text, file, domain)
    return domain


def parse_problem(text: str, file: str, domain: Domain) -> Problem:
    """The problem object, checked against `domain`; PlanningError naming `file` on bad PDDL."""
    header = _GENERATED_HEADER.match(text)
    if header is not None:
        seen = _checked_problems.get(text[header.end() :])
        if seen is not None and seen[0] is domain:
            return _renamed(seen[1], header.group(1))
    problem = _parse(_problem_parser(), text, file, "problem")
    if problem.domain_name != domain.name:
        raise PlanningError(f"{file}: problem is for domain {problem.domain_name!r}, not {domain.name!r}")
    _check_problem_symbols(text, file, domain, problem)
    if header is not None:
        if len(_checked_problems) >= _CHECKED_PROBLEMS_KEPT:
            _checked_problems.pop(next(iter(_checked_problems)), None)
        _checked_problems[text[header.end() :]] = (domain, problem)
    return problem


# The plan manager names each problem after its mission, so texts that differ only in that
# name recur (every mission of a replayed log plans from the same world). The name is one
# NAME token that only sets Problem.name, and no PDDL keyword ends in "_problem", so such a
# text parses and checks exactly as one already checked with another name; the library
# validates the new name when the problem is rebuilt with it.
_GENERATED_HEADER = re.compile(r"\(define \(problem ([A-Za-z][A-Za-z0-9_\-]*_problem)\)\n")
_CHECKED_PROBLEMS_KEPT = 64
_checked_problems: dict[str, tuple[Domain, Problem]] = {}


def _renamed(problem: Problem, name: str) -> Problem:
    if problem.name == name:
        return problem
    return Problem(
        name,
        domain_name=problem.domain_name,
        requirements=problem.requirements,
        objects=problem.objects,
        init=problem.init,
        goal=problem.goal,
        metric=problem.metric,
    )


@functools.lru_cache(maxsize=8)
def parse_task(domain_text: str, domain_file: str, problem_text: str, problem_file: str) -> ParsedTask:
    """Domain and problem parsed and checked (cached: a task is parsed once, then planned)."""
    domain = parse_domain(domain_text, domain_file)
    return ParsedTask(domain, parse_problem(problem_text, problem_file, domain))


def _parse(parser, text: str, file: str, what: str):
    try:
        return _call(parser, text)
    except lark.exceptions.UnexpectedInput as exc:
        detail = str(exc).splitlines()[0]
        raise PlanningError(f"{file}:{exc.line}:{exc.column}: PDDL syntax error in {what}: {detail}") from None
    except lark.exceptions.VisitError as exc:
        inner = exc.orig_exc
        line = getattr(getattr(exc, "obj", None), "meta", None)
        where = f"{file}:{line.line}:{line.column}" if line is not None and not line.empty else file
        raise PlanningError(f"{where}: invalid PDDL {what}: {inner}") from None
    except (PDDLError, ValueError, TypeError, AssertionError) as exc:
        raise PlanningError(f"{_mention(text, file, str(exc))}: invalid PDDL {what}: {exc}") from None


def _call(parser, text: str):
    try:
        return parser(text)
    except Exception:
        _domain_parser.cache_clear()
        _problem_parser.cache_clear()
        raise


def _check_problem_symbols(text: str, file: str, domain: Domain, problem: Problem) -> None:
    arity = {p.name: len(p.terms) for p in domain.predicates}
    types = set(domain.types) | {"object"}
    for obj in sorted(problem.objects, key=lambda o: o.name):
        for tag in sorted(obj.type_tags):
            if tag not in types:
                raise PlanningError(
                    f"{_where(text, file, str(obj.name))}: object {obj.name!r} has unknown type {tag!r}"
                )
    atoms = [f for f in problem.init if isinstance(f, Predicate)]
    atoms += _atoms(problem.goal)
    for atom in sorted(atoms, key=str):
        if atom.name not in arity:
            raise PlanningError(
                f"{_where(text, file, '(' + str(atom.name))}: predicate {atom.name!r} "
                f"is not declared in domain {domain.name!r}"
            )
        if len(atom.terms) != arity[atom.name]:
            raise PlanningError(
                f"{_where(text, file, str(atom))}: {atom} has {len(atom.terms)} arguments, "
                f"{atom.name!r} takes {arity[atom.name]}"
            )


def _check_action_predicates(text: str, file: str, domain: Domain) -> None:
    """Every predicate an action uses is declared with that arity (the library does not check)."""
    arity = {p.name: len(p.terms) for p in domain.predicates}
    for action in sorted(domain.actions, key=lambda a: a.name):
        for atom in _atoms(action.precondition) + _atoms(action.effect):
            if arity.get(atom.name) != len(atom.terms):
                problem = "is not declared" if atom.name not in arity else f"takes {arity[atom.name]} arguments"
                raise PlanningError(
                    f"{_where(text, file, '(' + str(atom.name) + ' ', after=f'(:action {action.name}')}: "
                    f"action {action.name!r} uses {atom}; "
                    f"predicate {atom.name!r} {problem}"
                )


def _atoms(formula: Formula | None) -> list[Predicate]:
    if isinstance(formula, Predicate):
        return [formula]
    if isinstance(formula, (And, Or, Imply)):
        return [a for op in formula.operands for a in _atoms(op)]
    if isinstance(formula, Not):
        return _atoms(formula.argument)
    if isinstance(formula, QuantifiedCondition):
        return _atoms(formula.condition)
    return []


def _mention(text: str, file: str, message: str) -> str:
    """`file:line` of the first name the library's message quotes (it gives no position)."""
    for name in re.findall(r"'([A-Za-z][\w\-]*)'", message):
        where = _where(text, file, name)
        if where != file:
            return where
    return file


def _where(text: str, file: str, needle: str, after: str = "") -> str:
    """`file:line` of the first `needle` (behind `after`, if given); the library keeps no positions."""
    start = text.find(after) if after else 0
    index = text.find(needle, max(start, 0))
    if index < 0:
        return file
    return f"{file}:{text.count(chr(10), 0, index) + 1}"
