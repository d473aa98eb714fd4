"""What a planner run can come to, and the event each outcome becomes.

Four outcomes, one event type each: PlanFound -> PlanProduced, NoPlanFound ->
PlanNotFound, PlanningTimeout -> PlanningTimedOut, PlannerFailure -> PlannerCrashed.
The outcome holds no mission identity; `outcome_event` adds it. The wall time is
recorded for the log and never used in a decision.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from orchestrator.events import Event, PlannerCrashed, PlanningTimedOut, PlanNotFound, PlanProduced
from orchestrator.planning.problem import PlanningTask


@dataclass(frozen=True, slots=True)
class PlanFound:
    """A plan: `actions` are (name, arg, ...) in PDDL parameter order, lowercase."""

    actions: tuple[tuple[str, ...], ...]
    cost: float
    planner: str
    planner_version: str
    wall_time: float
    input_hash: str


@dataclass(frozen=True, slots=True)
class NoPlanFound:
    planner: str
    reason: str
    input_hash: str
    wall_time: float = 0.0


@dataclass(frozen=True, slots=True)
class PlanningTimeout:
    planner: str
    time_limit: float
    input_hash: str


@dataclass(frozen=True, slots=True)
class PlannerFailure:
    planner: str
    exit_code: int
    detail: str
    input_hash: str


PlanOutcome = PlanFound | NoPlanFound | PlanningTimeout | PlannerFailure


class Planner(Protocol):
    """A planner behind the plan_manager: one task in, one outcome out."""

    @property
    def name(self) -> str: ...

    def plan(self, task: PlanningTask, time_limit: float = 60.0, memory_limit_mb: int = 2048) -> PlanOutcome:
        """Solve `task` within the limits; never raises for a planner-side failure."""
        ...


def outcome_event(outcome: PlanOutcome, mission_id: str, plan_id: str, problem: str = "") -> Event:
    """The event recording `outcome` for a mission (`plan_id` only matters for a plan)."""
    if isinstance(outcome, PlanFound):
        return PlanProduced(
            mission_id=mission_id,
            plan_id=plan_id,
            actions=outcome.actions,
            cost=outcome.cost,
            planner=outcome.planner,
            planner_version=outcome.planner_version,
            wall_time=outcome.wall_time,
            input_hash=outcome.input_hash,
            problem=problem,
        )
    if isinstance(outcome, NoPlanFound):
        return PlanNotFound(
            mission_id=mission_id,
            planner=outcome.planner,
            reason=outcome.reason,
            input_hash=outcome.input_hash,
            wall_time=outcome.wall_time,
        )
    if isinstance(outcome, PlanningTimeout):
        return PlanningTimedOut(
            mission_id=mission_id,
            planner=outcome.planner,
            time_limit=outcome.time_limit,
            input_hash=outcome.input_hash,
        )
    return PlannerCrashed(
        mission_id=mission_id,
        planner=outcome.planner,
        exit_code=outcome.exit_code,
        detail=outcome.detail,
        input_hash=outcome.input_hash,
    )
