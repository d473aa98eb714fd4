"""Fleet-scale figure: 1, 10 and 50 robots on the generated warehouse, one simulated hour each.

Orders arrive continuously (Poisson, 0.8 x what the fleet can serve at ~2 min an
order) and are driven through the SimAdapter exactly as the orchestrator would.
Prints wall seconds, speed-up over real time (targets: 10 robots >= 100x, 50 >= 20x),
and control steps next to the peer a fixed-step loop would run (every robot every
0.1 s). Usage: .venv/bin/python ops/bench/sim_fleet.py [--robots 1 10 50] [--sim-seconds 3600]
"""

from __future__ import annotations

import argparse
import time

from sim.adapter import SimAdapter
from sim.driver import OrderDriver
from sim.fleet import DT, Fleet
from sim.warehouse import drop_locations, generate_warehouse, pick_locations

TARGETS = {10: 100.0, 50: 20.0}


def run(robots: int, sim_seconds: float, seed: int) -> None:
    grid, scenario = generate_warehouse(robots)
    fleet = Fleet(scenario, seed, grid=grid)
    driver = OrderDriver(
        SimAdapter(fleet), pick_locations(scenario), drop_locations(scenario), rate=0.8 * robots / 120.0, seed=seed
    )
    start = time.perf_counter()
    stats = driver.run(sim_seconds)
    wall = time.perf_counter() - start
    fixed_steps = int(robots * sim_seconds / DT)
    target = TARGETS.get(robots)
    met = target is not None and sim_seconds / wall >= target
    verdict = "" if target is None else f" (target >= {target:g}x: {'met' if met else 'MISSED'})"
    print(f"fleet_{robots}_robots_wall: {wall:.2f} s")
    print(f"fleet_{robots}_robots_speedup: {sim_seconds / wall:.1f} x real time{verdict}")
    print(
        f"fleet_{robots}_robots_control_steps: {fleet.control_steps} steps "
        f"(fixed-step peer: {fixed_steps}, {fleet.control_steps / fixed_steps:.0%} of it)"
    )
    print(
        f"fleet_{robots}_robots_wall_per_step: {1e6 * wall / max(1, fleet.control_steps):.0f} us "
        "(everything: control, planning, operators, driver)"
    )
    failures = ", ".join(f"{k} {v}" for k, v in sorted(stats.failures.items())) or "none"
    print(
        f"fleet_{robots}_robots_orders: {stats.delivered} delivered of {stats.arrived} arrived "
        f"({stats.failed} failed steps: {failures}; out of service: {len(stats.out_of_service)})"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", type=int, nargs="+", default=[1, 10, 50])
    parser.add_argument("--sim-seconds", type=float, default=3600.0)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--quick", action="store_true", help="1 and 10 robots, 5 sim minutes")
    args = parser.parse_args()
    if args.quick:
        args.robots, args.sim_seconds = [1, 10], 300.0
    for n in args.robots:
        run(n, args.sim_seconds, args.seed)


if __name__ == "__main__":
    main()
