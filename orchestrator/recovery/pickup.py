"""Where to fetch a replacement component: the optimisation model of Eq. (1)-(2c), on OR-Tools.

Binary u_i per candidate location; minimise the robot's Euclidean distance to the
chosen one (1) subject to (2a) the location can give `quantity` without falling
below its own minimum, (2b) exactly one location, (2c) neither the location where the
component was found missing (the paper's "robot's current location": nothing was seen
there) nor the ordering location. The paper solved it
with Gurobi; here SCIP through `ortools.linear_solver`. A pure function of its
inputs: it records every candidate with its distance and why others were excluded.
"""

from __future__ import annotations

import functools
import threading
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from ortools.linear_solver import pywraplp

from orchestrator import fmath
from orchestrator.errors import OrchestratorError


@dataclass(frozen=True, slots=True)
class PickupCandidate:
    """A location holding components of the wanted type (Listing 1 count, Listing 2 minimum)."""

    location: str
    x: float
    y: float
    available: int
    minimum: int


@dataclass(frozen=True, slots=True)
class ScoredCandidate:
    location: str
    distance: float
    available: int
    minimum: int
    spare: int
    excluded: str | None

    def as_dict(self) -> dict[str, object]:
        return {
            "location": self.location,
            "distance": round(self.distance, 6),
            "available": self.available,
            "minimum": self.minimum,
            "spare": self.spare,
            "excluded": self.excluded,
        }


@dataclass(frozen=True, slots=True)
class PickupChoice:
    """The model's answer: `chosen` is None when no location is feasible."""

    chosen: str | None
    objective: float | None
    candidates: tuple[ScoredCandidate, ...]
    solver: str

    def as_dict(self) -> dict[str, object]:
        return {
            "chosen": self.chosen,
            "objective": None if self.objective is None else round(self.objective, 6),
            "candidates": [c.as_dict() for c in self.candidates],
            "solver": self.solver,
        }


class OptimisationError(OrchestratorError):
    """The solver could not be created or failed abnormally."""


def _exclusion(
    c: PickupCandidate,
    quantity: int,
    not_found_at: str | None,
    ordering_location: str | None,
    unavailable: Mapping[str, str],
) -> str | None:
    if c.location in unavailable:
        return f"{unavailable[c.location]} (2c)"
    if c.location == not_found_at:
        return "the component was not found here (2c)"
    if c.location == ordering_location:
        return "the ordering location itself (2c)"
    spare = c.available - c.minimum
    if spare < quantity:
        return f"would fall below its minimum: {c.available} - {c.minimum} = {spare} < {quantity} (2a)"
    return None


_SOLVERS = threading.local()


def _scip() -> pywraplp.Solver:
    """This thread's SCIP solver, cleared of any earlier model (creating and deleting one costs
    milliseconds, several times the solve; Clear keeps no variable, constraint or objective)."""
    solver = getattr(_SOLVERS, "scip", None)
    if solver is None:
        solver = pywraplp.Solver.CreateSolver("SCIP")
        if solver is None:
            raise OptimisationError("OR-Tools has no SCIP solver in this build")
        _SOLVERS.scip = solver
    else:
        solver.Clear()
    return solver


def choose_pickup_location(
    candidates: Sequence[PickupCandidate],
    robot_xy: tuple[float, float],
    quantity: int = 1,
    *,
    not_found_at: str | None = None,
    ordering_location: str | None = None,
    unavailable: Mapping[str, str] | None = None,
) -> PickupChoice:
    """Solve Eq. (1)-(2c) for the given candidates; deterministic for equal inputs.

    `not_found_at` is where the component was looked for and found missing (None: it was
    not looked for, e.g. the way there is blocked); where the robot stands is no reason.

    `unavailable` maps further locations to exclude (e.g. cut off by a closed
    corridor) to the reason, recorded with the candidate.

    Candidates are considered in name order and exact distance ties go to the first
    name, so the answer never depends on input order or solver internals.
    """
    return _choose(
        tuple(candidates),
        tuple(robot_xy),
        quantity,
        not_found_at,
        ordering_location,
        tuple(sorted((unavailable or {}).items())),
    )


@functools.lru_cache(maxsize=256)
def _choose(
    candidates: tuple[PickupCandidate, ...],
    robot_xy: tuple[float, float],
    quantity: int,
    not_found_at: str | None,
    ordering_location: str | None,
    unavailable_items: tuple[tuple[str, str], ...],
) -> PickupChoice:
    # Kept per inputs: a replay, or a fleet meeting the same failure, asks again (the answer is immutable).
    unavailable = dict(unavailable_items)
    ordered = sorted(candidates, key=lambda c: c.location)
    xr, yr = robot_xy
    scored = [
        ScoredCandidate(
            location=c.location,
            distance=fmath.hypot(xr - c.x, yr - c.y),
            available=c.available,
            minimum=c.minimum,
            spare=c.available - c.minimum,
            excluded=_exclusion(c, quantity, not_found_at, ordering_location, unavailable or {}),
        )
        for c in ordered
    ]
    solver = _scip()
    u = [solver.BoolVar(f"u_{i}") for i in range(len(ordered))]
    for i, (c, _s) in enumerate(zip(ordered, scored, strict=True)):
        # (2a) linear in u_i: (c_i - w_i) u_i >= q u_i
        solver.Add((c.available - c.minimum) * u[i] >= quantity * u[i])
        if c.location in (not_found_at, ordering_location) or c.location in (unavailable or {}):
            solver.Add(u[i] == 0)  # (2c)
    solver.Add(solver.Sum(u) == 1)  # (2b)
    # (1), with a tie-break far below any real distance difference (1e-9 m per rank).
    solver.Minimize(solver.Sum(u[i] * (s.distance + i * 1e-9) for i, s in enumerate(scored)))
    status = solver.Solve() if ordered else pywraplp.Solver.INFEASIBLE
    if status == pywraplp.Solver.OPTIMAL:
        chosen_index = next(i for i, var in enumerate(u) if var.solution_value() > 0.5)
        chosen = scored[chosen_index]
        return PickupChoice(chosen.location, chosen.distance, tuple(scored), "ortools-scip")
    if status in (pywraplp.Solver.INFEASIBLE, pywraplp.Solver.NOT_SOLVED):
        return PickupChoice(None, None, tuple(scored), "ortools-scip")
    raise OptimisationError(f"SCIP ended with status {status} on the pickup model")
