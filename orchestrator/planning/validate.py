"""Check a plan by simulating it on the problem parsed by the `pddl` library.

Each step's action must exist, its arguments must be objects of the parameter
types, its precondition must hold in the current state; effects are applied
(delete, then add); at the end the goal must hold. Covers the PDDL fragment the
amr_logistics domain uses (and/or/not/imply/forall/exists, atoms, action costs);
it is a checker, not a planner.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from itertools import product

from pddl.action import Action
from pddl.core import Domain, Problem
from pddl.logic.base import And, ExistsCondition, ForallCondition, Formula, Imply, Not, Or
from pddl.logic.functions import EqualTo, Increase, NumericFunction, NumericValue
from pddl.logic.predicates import Predicate
from pddl.logic.terms import Variable

from orchestrator.errors import PlanningError

Atom = tuple[str, ...]


@dataclass(frozen=True, slots=True)
class PlanCheck:
    """Outcome of simulating a plan: `error` is None when the plan is valid."""

    valid: bool
    cost: float
    error: str | None = None


@dataclass(frozen=True, slots=True)
class StepAccess:
    """What one plan step looked at and changed: the atoms its precondition's evaluation
    read (`("*", predicate)` when it scanned every atom of a predicate) and those its
    effects add or delete."""

    reads: frozenset[Atom]
    writes: frozenset[Atom]


def check_plan(
    domain: Domain, problem: Problem, actions: Sequence[tuple[str, ...]], *, reach_goal: bool = True
) -> PlanCheck:
    """Simulate `actions` ((name, arg, ...) tuples) from the problem's initial state; with
    `reach_goal=False` a valid prefix of a plan passes too."""
    try:
        cost = _simulate(domain, problem, actions, reach_goal)
    except PlanningError as exc:
        return PlanCheck(False, 0.0, str(exc))
    return PlanCheck(True, cost)


def step_accesses(domain: Domain, problem: Problem, actions: Sequence[tuple[str, ...]]) -> tuple[StepAccess, ...]:
    """What each step reads and changes, the plan run from the initial state.

    Preconditions are evaluated (and their reads recorded) but not required, so an
    invalid plan still gets an answer; an unknown action or a wrong argument count
    raises PlanningError naming the step. The cost function's increases are left out:
    they commute.
    """
    objects = _objects(domain, problem)
    state, _ = _initial_state(problem)
    by_name = {a.name: a for a in domain.actions}
    out: list[StepAccess] = []
    for step, (name, *args) in enumerate(actions):
        action = by_name.get(name)
        where = f"step {step} ({' '.join((name, *args))})"
        if action is None:
            raise PlanningError(f"{where}: the domain has no action {name!r}")
        if len(args) != len(action.parameters):
            raise PlanningError(f"{where}: {name} takes {len(action.parameters)} arguments")
        binding = {str(param.name): arg for param, arg in zip(action.parameters, args, strict=True)}
        reads: set[Atom] = set()
        if action.precondition is not None:
            _holds(action.precondition, binding, state, objects, reads)
        adds, deletes, _ = _effects(action, binding, None)
        state.difference_update(deletes)
        state.update(adds)
        out.append(StepAccess(frozenset(reads), frozenset(adds) | frozenset(deletes)))
    return tuple(out)


def _initial_state(problem: Problem) -> tuple[set[Atom], dict[Atom, float]]:
    state: set[Atom] = set()
    values: dict[Atom, float] = {}
    for fact in problem.init:
        if isinstance(fact, Predicate):
            state.add(_ground(fact, {}))
        elif isinstance(fact, EqualTo):
            head, value = fact.operands
            values[_ground(head, {})] = float(value.value)
    return state, values


def _simulate(domain: Domain, problem: Problem, actions: Sequence[tuple[str, ...]], reach_goal: bool) -> float:
    objects = _objects(domain, problem)
    state, values = _initial_state(problem)
    by_name = {a.name: a for a in domain.actions}
    cost = 0.0
    for step, (name, *args) in enumerate(actions):
        where = f"step {step} ({' '.join((name, *args))})"
        action = by_name.get(name)
        if action is None:
            raise PlanningError(f"{where}: the domain has no action {name!r}")
        if len(args) != len(action.parameters):
            raise PlanningError(f"{where}: {name} takes {len(action.parameters)} arguments")
        binding: dict[str, str] = {}
        for param, arg in zip(action.parameters, args, strict=True):
            if arg not in objects:
                raise PlanningError(f"{where}: {arg!r} is not an object of the problem")
            if not objects[arg] & set(param.type_tags or {"object"}):
                raise PlanningError(f"{where}: {arg!r} is not a {'/'.join(sorted(param.type_tags))}")
            binding[str(param.name)] = arg
        if action.precondition is not None and not _holds(action.precondition, binding, state, objects):
            raise PlanningError(f"{where}: precondition does not hold")
        cost += _apply(action, binding, state, values)
    if reach_goal and not _holds(problem.goal, {}, state, objects):
        raise PlanningError("the goal does not hold after the last step")
    return cost


def _objects(domain: Domain, problem: Problem) -> dict[str, set[str]]:
    parents = {str(k): (str(v) if v else "object") for k, v in domain.types.items()}
    objects: dict[str, set[str]] = {}
    for obj in [*problem.objects, *domain.constants]:
        tags: set[str] = {"object"}
        for tag in obj.type_tags:
            current: str | None = str(tag)
            while current is not None and current not in tags:
                tags.add(current)
                current = parents.get(current)
        objects[str(obj.name)] = tags
    return objects


def _ground(atom: Predicate | NumericFunction, binding: Mapping[str, str]) -> Atom:
    terms = [binding[str(t.name)] if isinstance(t, Variable) else str(t.name) for t in atom.terms]
    return (str(atom.name), *terms)


def _holds(f: Formula, binding: Mapping[str, str], state: set[Atom], objects, reads: set[Atom] | None = None) -> bool:
    """Whether `f` holds; with `reads`, every atom the evaluation looked at is added to it
    (short-circuiting included: the result is a function of exactly those atoms)."""
    if isinstance(f, Predicate):
        atom = _ground(f, binding)
        if reads is not None:
            reads.add(atom)
        return atom in state
    if isinstance(f, And):
        return all(_holds(op, binding, state, objects, reads) for op in f.operands)
    if isinstance(f, Or):
        return any(_holds(op, binding, state, objects, reads) for op in f.operands)
    if isinstance(f, Not):
        return not _holds(f.argument, binding, state, objects, reads)
    if isinstance(f, Imply):
        left, right = f.operands
        return not _holds(left, binding, state, objects, reads) or _holds(right, binding, state, objects, reads)
    if isinstance(f, (ForallCondition, ExistsCondition)):
        variables = sorted(f.variables, key=lambda v: str(v.name))
        if isinstance(f, ForallCondition) and isinstance(f.condition, Imply):
            left, right = f.condition.operands
            guard = _conjunction_atoms(left)
            if guard is not None:
                if reads is not None:  # the matches depend on every atom of the guard's predicates
                    reads.update(("*", str(atom.name)) for atom in guard)
                # only the bindings that make the guard true can falsify the implication
                matches = _matches(guard, dict(binding), variables, state, objects)
                if reads is not None:  # state (set) order must not decide which atoms get read
                    matches = iter(sorted(matches, key=lambda b: sorted(b.items())))
                return all(_holds(right, b, state, objects, reads) for b in matches)
        domains = [sorted(o for o, tags in objects.items() if tags & set(v.type_tags or {"object"})) for v in variables]
        results = (
            _holds(
                f.condition, {**binding, **{str(v.name): a for v, a in zip(variables, combo)}}, state, objects, reads
            )
            for combo in product(*domains)
        )
        return all(results) if isinstance(f, ForallCondition) else any(results)
    raise PlanningError(f"the plan checker does not handle the PDDL condition {f}")


def _conjunction_atoms(f: Formula) -> list[Predicate] | None:
    if isinstance(f, Predicate):
        return [f]
    if isinstance(f, And) and all(isinstance(op, Predicate) for op in f.operands):
        return list(f.operands)
    return None


def _matches(atoms, binding, variables, state, objects):
    """Every extension of `binding` to `variables` under which all `atoms` are in `state`."""
    if not atoms:
        if all(
            str(v.name) in binding and objects.get(binding[str(v.name)], set()) & set(v.type_tags or {"object"})
            for v in variables
        ):
            yield binding
        return
    first, rest = atoms[0], atoms[1:]
    for fact in state:
        if fact[0] != first.name or len(fact) != len(first.terms) + 1:
            continue
        extended = dict(binding)
        for term, value in zip(first.terms, fact[1:]):
            key = str(term.name)
            if not isinstance(term, Variable):
                ok = key == value
            else:
                ok = extended.setdefault(key, value) == value
            if not ok:
                break
        else:
            yield from _matches(rest, extended, variables, state, objects)


def _apply(action: Action, binding: Mapping[str, str], state: set[Atom], values: dict[Atom, float]) -> float:
    adds, deletes, cost = _effects(action, binding, values)
    state.difference_update(deletes)
    state.update(adds)
    return cost


def _effects(
    action: Action, binding: Mapping[str, str], values: dict[Atom, float] | None
) -> tuple[list[Atom], list[Atom], float]:
    """The atoms the action adds and deletes, and what it adds to the cost (0 without `values`)."""
    effects = action.effect.operands if isinstance(action.effect, And) else (action.effect,)
    adds: list[Atom] = []
    deletes: list[Atom] = []
    cost = 0.0
    for effect in effects:
        if isinstance(effect, Predicate):
            adds.append(_ground(effect, binding))
        elif isinstance(effect, Not) and isinstance(effect.argument, Predicate):
            deletes.append(_ground(effect.argument, binding))
        elif isinstance(effect, Increase):
            _, amount = effect.operands
            if values is None:
                continue
            if isinstance(amount, NumericValue):
                cost += float(amount.value)
            else:
                key = _ground(amount, binding)
                if key not in values:
                    raise PlanningError(f"{action.name}: cost {' '.join(key)} is not in the problem")
                cost += values[key]
        else:
            raise PlanningError(f"the plan checker does not handle the PDDL effect {effect}")
    return adds, deletes, cost
