"""Which steps of a sequential plan must keep their order when its robots run in parallel.

Two steps interfere when one changes an atom the other reads or changes (reads are
the atoms the precondition's evaluation looked at, changes the effects' atoms:
`validate.step_accesses`). If every interfering pair keeps the plan's order, each
step sees the atoms it reads as in the sequential plan and the last change of every
atom is the plan's, so every such execution is as valid as the plan and ends in the
same state -- a priority's `must-precede`, a hand-over, any shared resource. A robot's
branch keeps its own order; `cross_robot_waits` names, per step, the fewest steps of
other robots it must wait for. It computes orders only; `bt_export` writes the nodes.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence

from orchestrator.planning.validate import Atom, StepAccess

WILDCARD = "*"


def step_dependencies(accesses: Sequence[StepAccess]) -> tuple[frozenset[int], ...]:
    """For each step, the earlier steps it interferes with (enough of them that, taken
    with their own dependencies, every interfering earlier step is covered)."""
    last_writer: dict[Atom, int] = {}
    readers: dict[Atom, list[int]] = defaultdict(list)  # since the atom's last change
    # A `("*", p)` read depends on every atom of predicate p: on every change of one.
    scans: dict[str, list[int]] = defaultdict(list)
    changes: dict[str, list[int]] = defaultdict(list)
    out: list[frozenset[int]] = []
    for step, access in enumerate(accesses):
        deps: set[int] = set()
        for atom in access.reads:
            if atom[0] == WILDCARD:
                deps.update(changes[atom[1]])
                scans[atom[1]].append(step)
            elif atom in last_writer:
                deps.add(last_writer[atom])
        for atom in access.writes:
            if atom in last_writer:
                deps.add(last_writer[atom])
            deps.update(readers[atom])
            deps.update(scans[atom[0]])
        for atom in access.reads:
            if atom[0] != WILDCARD:
                readers[atom].append(step)
        for atom in access.writes:
            last_writer[atom] = step
            readers[atom] = []
            changes[atom[0]].append(step)
        deps.discard(step)
        out.append(frozenset(deps))
    return tuple(out)


def cross_robot_waits(robots: Sequence[str], dependencies: Sequence[frozenset[int]]) -> dict[int, tuple[int, ...]]:
    """Step -> the steps of other robots it must wait for, none implied by another wait.

    `robots[i]` is the robot doing step i; steps of one robot run in plan order. A
    step's knowledge is which step of every robot is known done when it starts (the
    previous step of its robot's, and what each awaited step knew): a dependency
    already known is not waited for again.
    """
    known_after: list[dict[str, int]] = []
    previous: dict[str, int] = {}
    waits: dict[int, tuple[int, ...]] = {}
    for step, robot in enumerate(robots):
        known = dict(known_after[previous[robot]]) if robot in previous else {}
        awaited: list[int] = []
        for dep in sorted(dependencies[step], reverse=True):
            other = robots[dep]
            if other == robot or known.get(other, -1) >= dep:
                continue
            awaited.append(dep)
            for who, last in known_after[dep].items():
                if known.get(who, -1) < last:
                    known[who] = last
        known[robot] = step
        known_after.append(known)
        previous[robot] = step
        if awaited:
            waits[step] = tuple(sorted(awaited))
    return waits
