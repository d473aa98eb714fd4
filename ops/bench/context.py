"""What the valid-plan check costs per tick now that it also checks the battery (issue 13).

The lab world with case 4.1's first plan; before each check a pose report is folded (as
several arrive a second while the robot drives). Times, in the same run: the component
check alone (main's PlanFeasible, the peer), the whole check (components, then the plan's
energy against the battery), the energy estimate alone, and Table 1's context from an
order's deadline. One line per figure: `name: value unit`. Usage: python ops/bench/context.py [N]
"""

from __future__ import annotations

import statistics
import sys
import time

from orchestrator.events import ObservationRecorded, PolicyConfigured
from orchestrator.knowledge.world import WorldModel
from orchestrator.mission import plan_nodes
from orchestrator.mission.context import MissionContext
from orchestrator.mission.energy import plan_demand
from orchestrator.mission.state import MissionOrder, MissionState, PlanStep
from orchestrator.mission.task_context import task_context

PLAN = (
    ("undock", "idmind"),
    ("move_base", "dock", "warehouse_1", "idmind"),
    ("wait_until_loading", "warehouse_1", "box_1", "idmind"),
    ("move_base", "warehouse_1", "workstation_1", "idmind"),
    ("wait_until_unload", "workstation_1", "box_1", "idmind"),
    ("dock", "idmind"),
)


class _Clock:
    def now(self) -> float:
        return 10.0


def _context() -> MissionContext:
    order = MissionOrder("order_1", "workstation_1", "box", "box_1", order_class="urgent", deadline=300.0)
    state = MissionState("m", "idmind", orders={"order_1": order}, steps=[PlanStep(a) for a in PLAN])
    state.component_orders = {"box_1": "order_1"}
    return MissionContext(state, WorldModel.lab(), _Clock(), None, None, PolicyConfigured())  # type: ignore[arg-type]


def _components_only(ctx: MissionContext):
    believed = {c.name: c.believed_location for c in ctx.world.components()}
    for step in ctx.state.steps:
        loads = step.status == "pending" and step.name == "wait_until_loading"
        if loads and believed.get(step.action[2]) != step.action[1]:
            return step
    return None


def _time(n: int, ctx: MissionContext, call) -> float:
    """Median microseconds of `call(ctx)`, a pose report folded before each."""
    samples = []
    for i in range(n):
        pose = {"robot": "idmind", "x": 0.001 * i, "y": 0.5, "theta": 0.0, "battery": 1.0 - 1e-6 * i}
        ctx.world.apply(ObservationRecorded("sim", "pose", pose), i + 2)
        start = time.perf_counter()
        call(ctx)
        samples.append((time.perf_counter() - start) * 1e6)
    return statistics.median(samples)


def main(argv: list[str]) -> int:
    n = int(argv[1]) if len(argv) > 1 else 2000
    ctx = _context()
    assert plan_nodes.infeasibility(ctx) is None, "the lab's first plan must be feasible on a full battery"
    order = ctx.state.orders["order_1"]
    figures = {
        "valid_plan_check_components_only (peer: main)": _time(n, ctx, _components_only),
        "valid_plan_check_with_battery": _time(n, ctx, plan_nodes.infeasibility),
        "plan_energy_estimate": _time(n, ctx, lambda c: plan_demand(PLAN, c.world, (0.0, 0.0), c.energy)),
        "table_1_context_from_deadline": _time(n, ctx, lambda c: task_context(c, order)),
    }
    for name, value in figures.items():
        print(f"{name}: {value:.1f} us (median of {n})")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
