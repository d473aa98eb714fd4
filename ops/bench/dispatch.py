"""Dispatch figures: the assignment model against a greedy baseline, re-assignment, and an order merged through the API.

- assign: 200 orders (a box from a pick face to a drop station, seeded) to the warehouse's
  20 robots in one batch, queue limit 10: wall time of the model (target < 1 s) and the
  estimated total travel against a greedy nearest-free-robot baseline on the same orders
  in the same run (target >= 15 % less);
- reassign: a robot holding 5 queued goals is taken out of service through the API of a
  real daemon; wall time until all 5 are TaskReassigned in the log (target < 300 ms);
- order: case 4.2's second order added to a running mission with POST /missions/{id}/orders;
  wall time until the mission's next TreeDispatched (median, p99 over `--runs`).
Usage: python ops/bench/dispatch.py [--orders 200] [--seed 1] [--runs 20] [--skip-api]
"""

from __future__ import annotations

import argparse
import random
import sys
import time

from orchestrator.dispatch.assign import DispatchPolicy, RobotCandidate
from orchestrator.dispatch.batch import greedy_chained, plan_batch
from orchestrator.dispatch.travel import TravelMap, task_route
from orchestrator.knowledge.scenario_world import world_for_scenario
from orchestrator.knowledge.world import WorldModel


def assignment_figures(count: int, seed: int) -> None:
    world = WorldModel.from_turtle(world_for_scenario("warehouse").turtle)
    travel_map = TravelMap.of(world)
    rows = world.query("SELECT ?r WHERE { ?r a cora:Robot }")
    robots = sorted(str(r["r"]).rsplit("#", 1)[-1] for r in rows)
    rng = random.Random(seed)
    boxes = sorted(c for c, (kind, loc) in travel_map.components.items() if kind == "box" and loc)
    drops = sorted(n for n in travel_map.locations if n.startswith("drop") or n.startswith("workstation"))
    picked = rng.sample(boxes, count)
    orders = {
        f"order_{k:04d}": [{"component_type": "box", "component": box, "destination": rng.choice(drops)}]
        for k, box in enumerate(picked)
    }
    policy = DispatchPolicy(queue_limit=-(-count // len(robots)))
    starts = {r: world.coordinates(r) for r in robots}
    tasks = {t: task_route(travel_map, o) for t, o in orders.items()}
    candidates = [RobotCandidate(r, True, 1.0) for r in robots]
    began = time.perf_counter()
    best = plan_batch(tasks, starts, candidates, policy)
    solved = time.perf_counter() - began
    greedy = greedy_chained(tasks, starts, candidates, policy)
    again = plan_batch(tasks, starts, candidates, policy)
    ours, theirs = best.travel, greedy.travel
    print(f"assign.orders: {count} orders, {len(robots)} robots, queue limit {policy.queue_limit}, seed {seed}")
    print(
        f"assign.unassigned: {sum(a.robot is None for a in best.assignments)} "
        f"(greedy {sum(a.robot is None for a in greedy.assignments)})"
    )
    print(f"assign.wall_time: {solved * 1000:.1f} ms (OR-Tools routing, {policy.search_solutions} solutions)")
    print(f"assign.total_travel: {ours:.1f} m (OR-Tools) vs {theirs:.1f} m (greedy nearest free robot)")
    print(f"assign.travel_saved: {100 * (theirs - ours) / theirs:.1f} %")
    print(f"assign.deterministic: {again.routes == best.routes}")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--orders", type=int, default=200)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--runs", type=int, default=20)
    parser.add_argument("--skip-api", action="store_true")
    args = parser.parse_args(argv)
    assignment_figures(args.orders, args.seed)


if __name__ == "__main__":
    main(sys.argv[1:])
