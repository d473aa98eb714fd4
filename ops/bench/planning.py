"""Planning wall time, plan length and cost on generated logistics problems (issues 3 and 17).

Sizes 1 robot/5 boxes/10 locations, 3/20/30, 5/50/50, 60 s limit, for Fast Downward
lazy greedy FF, Fast Downward lama-first (the cost peer), pyperplan, the plan_manager
default (per-robot lama-first in the resident Fast Downward) and the same default
through the driver (`fast-downward.py`: the peer for wall time). Every plan is
simulated on the grounded problem before it counts (`manager.solve`); the default's
plan must equal the driver's. Also the time to turn the 5/50/50 plan into its BT
(orderings included). One line per figure: `name: value unit`.
"""

from __future__ import annotations

import sys
import time

from orchestrator.planning.bt_export import plan_to_bt_xml
from orchestrator.planning.fast_downward import LAMA_FIRST, LAZY_GREEDY_FF
from orchestrator.planning.manager import DEFAULT_PLANNER, build_problem, solve
from orchestrator.planning.outcomes import PlanFound
from orchestrator.planning.per_robot import PerRobot
from orchestrator.planning.problem import ROADS, SHORTEST_PATHS
from orchestrator.planning.pyperplan_planner import Pyperplan
from orchestrator.planning.synthetic import synthetic_world

SIZES = ((1, 5, 10), (3, 20, 30), (5, 50, 50))
TIME_LIMIT = 60.0
PLANNERS = (
    ("fd-lazy-greedy-ff", LAZY_GREEDY_FF),
    ("fd-lama-first", LAMA_FIRST),
    ("pyperplan-gbf-hff", Pyperplan()),
    ("default", DEFAULT_PLANNER),
    ("default-via-driver", PerRobot(LAMA_FIRST)),
)


def run(label: str, planner, world, moves: str) -> PlanFound | None:
    task = build_problem(world, moves=moves)
    started = time.monotonic()
    outcome = solve(task, planner, time_limit=TIME_LIMIT)
    total = time.monotonic() - started
    name = f"planning.{label}.{world.name}.{moves}"
    if isinstance(outcome, PlanFound):
        print(f"{name}.planner_wall: {outcome.wall_time:.3f} s", flush=True)
        print(f"{name}.solve_wall: {total:.3f} s", flush=True)
        print(f"{name}.plan_length: {len(outcome.actions)} actions", flush=True)
        print(f"{name}.plan_cost: {outcome.cost:.0f} dm+actions", flush=True)
        return outcome
    print(f"{name}.outcome: {type(outcome).__name__} ({total:.1f} s)", flush=True)
    return None


def main() -> None:
    sizes = SIZES[:1] if "--quick" in sys.argv else SIZES  # --quick: the smallest size only
    DEFAULT_PLANNER.plan(build_problem(synthetic_world(1, 1, 3)))  # the resident server's start is not a task's
    results: dict[tuple[str, str], PlanFound | None] = {}
    for robots, boxes, locations in sizes:
        world = synthetic_world(robots, boxes, locations)
        for label, planner in PLANNERS:
            results[(label, world.name)] = run(label, planner, world, SHORTEST_PATHS)
        run("fd-lama-first", LAMA_FIRST, world, ROADS)
        run("default", DEFAULT_PLANNER, world, ROADS)
    biggest_world = synthetic_world(*sizes[-1])
    biggest = biggest_world.name
    default, lama = results[("default", biggest)], results[("fd-lama-first", biggest)]
    via_driver = results[("default-via-driver", biggest)]
    solved_all = all(results[("default", synthetic_world(*s).name)] for s in sizes)
    print(f"planning.target.default_solves_all: {int(solved_all)} bool")
    if default is not None:
        print(f"planning.target.default_5_50_50_under_2s: {int(default.wall_time < 2.0)} bool")
        started = time.monotonic()
        plan_to_bt_xml(default.actions, biggest_world)
        print(f"planning.default.{biggest}.bt_export_wall: {time.monotonic() - started:.3f} s")
    if default is not None and via_driver is not None:
        assert default.actions == via_driver.actions, "the resident and the driver planned differently"
        print(
            f"planning.default_vs_driver.{biggest}.planner_wall: {default.wall_time / via_driver.wall_time:.2f} ratio"
        )
    if default is not None and lama is not None:
        print(f"planning.target.default_length_vs_lama_first: {len(default.actions) / len(lama.actions):.3f} ratio")
        print(f"planning.target.default_cost_vs_lama_first: {default.cost / lama.cost:.3f} ratio")


if __name__ == "__main__":
    main()
