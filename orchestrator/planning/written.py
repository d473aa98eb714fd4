"""A plan written by a person (Fig. 3's operator): PDDL plan text checked against the world it must run in.

The text is parsed as a plan, every step is simulated on the task the planner would get
for the same world (`manager.build_problem`): the first step whose action, arguments or
precondition fail is named, with its number, and a plan that does not reach the goal is
refused too. Both the API (before it records the plan) and the mission (before it
dispatches it, the world having moved on) call it. It plans nothing.
"""

from __future__ import annotations

from dataclasses import dataclass

from orchestrator.errors import PlanningError
from orchestrator.planning.bt_export import check_plan_objects
from orchestrator.planning.manager import build_problem, check_task
from orchestrator.planning.plan_text import parse_plan_text
from orchestrator.planning.validate import check_plan
from orchestrator.planning.world import WorldState


@dataclass(frozen=True, slots=True)
class WrittenPlanCheck:
    """The plan's actions and cost, or why it is refused (`error`, naming the failing step)."""

    actions: tuple[tuple[str, ...], ...]
    cost: float = 0.0
    error: str | None = None


def check_written_plan(text: str, world: WorldState, source: str = "<plan>") -> WrittenPlanCheck:
    """Parse and simulate `text` on `world`'s task (see module docstring)."""
    try:
        actions = parse_plan_text(text, source)
    except PlanningError as exc:
        return WrittenPlanCheck((), 0.0, str(exc))
    if not actions:
        return WrittenPlanCheck((), 0.0, f"{source}: the plan has no steps")
    try:
        check_plan_objects(actions, world)
    except PlanningError as exc:
        return WrittenPlanCheck(actions, 0.0, str(exc))
    task = build_problem(world)
    parsed = check_task(task)
    for k in range(1, len(actions) + 1):
        prefix = check_plan(parsed.domain, parsed.problem, actions[:k], reach_goal=False)
        if not prefix.valid:
            step = " ".join(actions[k - 1])
            why = (prefix.error or "").split("): ", 1)[-1]  # the checker's own "step N-1 (...)" prefix
            return WrittenPlanCheck(actions, 0.0, f"step {k} ({step}): {why}")
    full = check_plan(parsed.domain, parsed.problem, actions)
    if not full.valid:
        return WrittenPlanCheck(actions, 0.0, f"the plan does not reach the goal: {full.error}")
    return WrittenPlanCheck(actions, full.cost)


__all__ = ["WrittenPlanCheck", "check_written_plan"]
