"""Fleet snapshot figures: size and speed of Fleet.snapshot() / Fleet.restore() on the 20-robot warehouse.

Three states of the generated warehouse driven by the order driver: all robots idle at
their docks (before any work), idle again after a shift (back at the docks, each with
its last path and MPC warm start), and most robots navigating. For each: the snapshot's
JSON size and zlib-compressed size, in total and per robot (targets: <= 2 kB per idle
robot, <= 10 kB per navigating robot, compressed); the time to take it (target < 50 ms)
and to restore it (target < 200 ms), also with the first control tick after the restore
(paths and controllers are rebuilt on first use); and, as the peer, the time a takeover
without snapshots needs: re-running the simulation from t = 0 to the same instant.
Usage: .venv/bin/python ops/bench/sim_snapshot.py [--robots 20] [--seed 1]
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import time
import zlib

from sim.adapter import SimAdapter
from sim.driver import OrderDriver
from sim.fleet import DT, Fleet
from sim.warehouse import drop_locations, generate_warehouse, pick_locations


class ShiftDriver(OrderDriver):
    """The order driver with no new orders after `last_order` (robots then finish and go home)."""

    def __init__(self, *args, last_order: float = math.inf, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.last_order = last_order

    def _arrivals(self) -> None:
        if self.adapter.now() < self.last_order:
            super()._arrivals()


def median_ms(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return 1e3 * statistics.median(times)


def state_at(robots: int, seed: int, label: str) -> tuple[Fleet, float]:
    """A fleet in state `label` and the wall seconds the simulation took to get there."""
    grid, scenario = generate_warehouse(robots)
    fleet = Fleet(scenario, seed, grid=grid)
    picks, drops = pick_locations(scenario), drop_locations(scenario)
    start = time.perf_counter()
    if label == "navigating":
        driver = ShiftDriver(SimAdapter(fleet), picks, drops, rate=robots / 100.0, seed=seed)
        while len(fleet._moving) < 0.75 * robots and fleet.now < 900.0:
            driver.run(fleet.now + 1.0)
    elif label == "idle_after_shift":
        driver = ShiftDriver(SimAdapter(fleet), picks, drops, rate=robots / 100.0, seed=seed, last_order=300.0)
        driver.run(300.0)
        while not all(r.docked for r in fleet.robots.values()) and fleet.now < 1200.0:
            driver.run(fleet.now + 5.0)
    return fleet, time.perf_counter() - start


def measure(robots: int, seed: int, label: str) -> None:
    fleet, rerun = state_at(robots, seed, label)
    moving = len(fleet._moving)
    snapshot = fleet.snapshot()
    text = json.dumps(snapshot, separators=(",", ":"))
    packed = zlib.compress(text.encode("utf-8"))
    idle = label != "navigating"
    target = 2048 if idle else 10240
    per_robot = len(packed) / robots
    verdict = "met" if per_robot <= target else "MISSED"
    name = f"snapshot_{robots}_robots_{label}"
    print(
        f"{name}_state: t={fleet.now:.1f} s, {moving} of {robots} navigating, {sum(r.docked for r in fleet.robots.values())} docked"
    )
    print(f"{name}_json: {len(text)} bytes ({len(text) / robots:.0f} B per robot)")
    print(
        f"{name}_zlib: {len(packed)} bytes ({per_robot:.0f} B per robot; "
        f"target <= {target // 1024} kB per {'idle' if idle else 'navigating'} robot: {verdict})"
    )
    take = median_ms(fleet.snapshot, 15)
    print(f"{name}_take: {take:.1f} ms (target < 50 ms: {'met' if take < 50 else 'MISSED'})")
    print(f"{name}_encode_json: {median_ms(lambda: json.dumps(snapshot, separators=(',', ':')), 15):.1f} ms")
    data = json.loads(text)
    grid, scenario = fleet.grid, fleet.scenario
    restore = median_ms(lambda: Fleet.restore(scenario, data, grid=grid), 7)
    print(f"{name}_restore: {restore:.1f} ms (target < 200 ms: {'met' if restore < 200 else 'MISSED'})")

    def restore_and_tick() -> None:
        restored = Fleet.restore(scenario, data, grid=grid)
        restored.run_until(restored.now + 1.5 * DT)  # past the next multiple of DT, where the tick is

    tick = median_ms(restore_and_tick, 7)
    print(f"{name}_restore_and_first_tick: {tick:.1f} ms (the restored paths and MPCs are built in that tick)")
    if rerun > 0:
        print(
            f"{name}_rerun_from_start: {1e3 * rerun:.0f} ms (peer: a takeover by re-running to t={fleet.now:.0f} s; "
            f"restore is {1e3 * rerun / restore:.0f}x faster)"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", type=int, default=20)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--quick", action="store_true", help="5 robots")
    args = parser.parse_args()
    if args.quick:
        args.robots = 5
    for label in ("idle", "idle_after_shift", "navigating"):
        measure(args.robots, args.seed, label)


if __name__ == "__main__":
    main()
