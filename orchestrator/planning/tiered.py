"""An optimal search first, a satisficing planner when it runs out of time.

Mission tasks of one robot and a few orders are small: A* with the admissible
h^max heuristic (it supports the domain's derived predicates) finds a cost-optimal
plan in a fraction of a second, so a replan takes the best route (the plan of
Fig. 16 rather than a detour). Large tasks time out of that budget and go to
the satisficing planner. The outcome names the planner that produced it. Both run
in the resident Fast Downward (`resident.py`): the same plans as the driver's, without
its interpreter starts.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from orchestrator.planning.fast_downward import LAMA_FIRST, FastDownward
from orchestrator.planning.outcomes import NoPlanFound, PlanFound, Planner, PlanOutcome
from orchestrator.planning.per_robot import PerRobot
from orchestrator.planning.problem import PlanningTask
from orchestrator.planning.resident import ResidentFastDownward

OPTIMAL_HMAX = ResidentFastDownward(FastDownward(alias=None, search="astar(hmax())", label="astar-hmax"))


@dataclass(frozen=True)
class OptimalFirst:
    """Run `optimal` within `budget` seconds; on timeout (or a crash) run `fallback`."""

    optimal: Planner = OPTIMAL_HMAX
    fallback: Planner = field(default_factory=lambda: PerRobot(ResidentFastDownward(LAMA_FIRST)))
    budget: float = 10.0

    @property
    def name(self) -> str:
        return f"optimal-first({self.optimal.name}, {self.fallback.name})"

    def plan(self, task: PlanningTask, time_limit: float = 60.0, memory_limit_mb: int = 2048) -> PlanOutcome:
        first = self.optimal.plan(task, time_limit=min(self.budget, time_limit), memory_limit_mb=memory_limit_mb)
        if isinstance(first, (PlanFound, NoPlanFound)):  # a plan, or a proof that none exists
            return first
        return self.fallback.plan(task, time_limit=time_limit, memory_limit_mb=memory_limit_mb)
