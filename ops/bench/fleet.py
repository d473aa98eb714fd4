"""A shift on the shared warehouse: 20 robots in one world, hundreds of orders, `--pace max`, SQLite.

The daemon's core runs in this process (a FleetWorker: the world, every mission,
the log), orders arrive as goals at seeded random sim times (each names a box at a
pick face, a drop station, and a robot, in turn: dispatch is not the figure here),
and the shift runs to its end. Figures, one line each (`name: value unit`):
- wall time and how many times faster than real time (target >= 50x);
- orders delivered / aborted of those given;
- the minimum distance between any two robots over the shift (sampled every world
  step) against the sum of their radii: a collision is a distance below it;
- the longest a robot waited for another (stopped or waiting with a robot as its
  blocker, without a break);
- the log: events and bytes (payload + metadata as stored) per robot-hour
  (target <= 300 kB), and what share of it is poses and world snapshots.
Usage: python ops/bench/fleet.py [--robots 20] [--hours 8] [--orders 480] [--seed 1] [--quick] [--keep PATH]
"""

from __future__ import annotations

import argparse
import itertools
import random
import tempfile
import threading
import time
from collections import Counter
from pathlib import Path

import numpy as np

from orchestrator.events import PolicyConfigured
from orchestrator.log import configure_logging
from orchestrator.runtime.worker import FleetSource, FleetWorker
from orchestrator.service.goals import GoalIn, accept_goal
from orchestrator.store import open_store
from sim.scenario import load_scenario

SCENARIO = "warehouse"


def orders(count: int, hours: float, robots: list[str], seed: int) -> list[tuple[float, GoalIn]]:
    """`count` goals at uniform random sim times over the shift, each a box from a pick face to a drop."""
    scenario = load_scenario(SCENARIO)
    rng = random.Random(seed)
    boxes: dict[str, list[str]] = {}
    for item in scenario.items:
        boxes.setdefault(item.location, []).append(item.id)
    picks = sorted(boxes)
    drops = sorted(n for n, loc in scenario.locations.items() if loc.kind == "workstation")
    times = sorted(rng.uniform(0.0, hours * 3600.0 * 0.95) for _ in range(count))
    out = []
    turn = itertools.cycle(robots)
    for k, at in enumerate(times):
        pick = rng.choice([p for p in picks if boxes[p]])
        box = boxes[pick].pop(0)
        goal = GoalIn.model_validate(
            {
                "mission_id": f"order_{k + 1:04d}",
                "robot": next(turn),
                "orders": [{"order_id": "o1", "component_type": "box", "component": box,
                            "destination": rng.choice(drops)}],
            }
        )  # fmt: skip
        out.append((at, goal))
    return out


class Watch:
    """Distances and waits, sampled from the world after every step (the bench's eyes, not the log's)."""

    def __init__(self) -> None:
        self.min_distance = float("inf")
        self.closest: tuple[str, str, float] = ("", "", 0.0)
        self.waiting_since: dict[str, float] = {}
        self.longest_wait = (0.0, "")

    def sample(self, fleet) -> None:
        names = sorted(fleet.robots)
        robots = [fleet.robots[n] for n in names]
        xy = np.array([r.pose[:2] for r in robots])
        d = np.sqrt(((xy[:, None, :] - xy[None, :, :]) ** 2).sum(-1))
        radii = np.array([r.radius for r in robots])
        slack = d - (radii[:, None] + radii[None, :])
        np.fill_diagonal(slack, np.inf)
        i, j = np.unravel_index(np.argmin(slack), slack.shape)
        if d[i, j] < self.min_distance:
            self.min_distance = float(d[i, j])
            self.closest = (names[i], names[j], fleet.now)
        self.radii = float(radii[i] + radii[j])
        for name, robot in zip(names, robots):
            blocker = getattr(robot, "_blocker", None)
            waiting = robot.mode in ("stop", "wait") and blocker is not None and blocker[0] == "robot"
            if waiting:
                since = self.waiting_since.setdefault(name, fleet.now)
                if fleet.now - since > self.longest_wait[0]:
                    self.longest_wait = (fleet.now - since, name)
            else:
                self.waiting_since.pop(name, None)


def run(robots: int, hours: float, count: int, seed: int, keep: Path | None = None) -> None:
    scenario = load_scenario(SCENARIO)
    names = [r.name for r in scenario.robots][:robots]
    plan = orders(count, hours, names, seed)
    with tempfile.TemporaryDirectory() as tmp:
        path = keep or Path(tmp) / "shift.db"
        if path.exists():
            raise SystemExit(f"{path}: exists; --keep writes a new log")
        store = open_store(f"sqlite:///{path}")
        worker = FleetWorker(store, FleetSource(SCENARIO, seed), pace=0.0)
        stop = threading.Event()
        watch = Watch()
        end = hours * 3600.0
        pending = list(plan)
        began = time.perf_counter()
        worker.heartbeat()
        while worker.loop.now < end or worker.drivers:
            given = False
            while pending and pending[0][0] <= worker.loop.now:
                _, goal = pending.pop(0)
                accept_goal(store, goal, PolicyConfigured(max_sim_time=hours * 3600.0 + 3600.0))
                given = True
            if given:
                worker.heartbeat()
            worker.step(stop)
            if worker.world is not None:
                watch.sample(worker.world.fleet)
            if worker.wall() - worker._beat > worker.heartbeat_every:
                worker.heartbeat()
            if worker.loop.now > end + 3600.0:
                break
        wall = time.perf_counter() - began
        sim = worker.loop.now
        ends = Counter()
        for k in range(count):
            last = [r.event_type for r in store.read_stream(f"mission-order_{k + 1:04d}", decode=False)]
            ends["delivered" if "MissionCompleted" in last else "aborted" if "MissionAborted" in last else "open"] += 1
        records = store.read_all(decode=False)
        size = Counter()
        total = 0
        for r in records:
            n = len(r.payload_json) + len(r.metadata_json) if hasattr(r, "payload_json") else _size(r)
            total += n
            key = (
                "poses" if r.event_type == "ObservationRecorded" and r.stream_id.startswith("robot-") else r.event_type
            )
            size[key] += n
        worker.stop_work()  # as a daemon that stops: its leases given back, a snapshot and a checkpoint written
        store.close()
    robot_hours = robots * sim / 3600.0
    print(f"fleet_shift_wall: {wall:.1f} s for {sim / 3600.0:.2f} h of {robots} robots")
    print(
        f"fleet_shift_speedup: {sim / wall:.1f} x real time (target >= 50x: {'met' if sim / wall >= 50 else 'MISSED'})"
    )
    print(
        f"fleet_shift_orders: {ends['delivered']} delivered, {ends['aborted']} aborted, {ends['open']} open of {count}"
    )
    a, b, at = watch.closest
    verdict = "no collision" if watch.min_distance >= watch.radii else "COLLISION"
    print(
        f"fleet_shift_min_distance: {watch.min_distance:.3f} m between {a} and {b} at t={at:.1f} s "
        f"(sum of radii {watch.radii:.2f} m: {verdict})"
    )
    print(f"fleet_shift_longest_wait_for_a_robot: {watch.longest_wait[0]:.1f} s ({watch.longest_wait[1] or 'none'})")
    print(
        f"fleet_shift_log: {len(records) / robot_hours:.0f} events, {total / robot_hours / 1000:.0f} kB per robot-hour "
        f"(target <= 300 kB; poses {size['poses'] / max(1, total):.0%}, "
        f"snapshots {size['WorldSnapshot'] / max(1, total):.0%}, ticks {size['TreeTicked'] / max(1, total):.0%})"
    )


def _size(record) -> int:
    import orjson

    return len(orjson.dumps(record.payload)) + len(orjson.dumps(record.metadata))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", type=int, default=20)
    parser.add_argument("--hours", type=float, default=8.0)
    parser.add_argument("--orders", type=int, default=480)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--quick", action="store_true", help="5 robots, a quarter of an hour, 10 orders")
    parser.add_argument("--keep", type=Path, help="write the shift's log to this SQLite file and keep it")
    args = parser.parse_args()
    if args.quick:
        args.robots, args.hours, args.orders = 5, 0.25, 10
    configure_logging("warning")
    run(args.robots, args.hours, args.orders, args.seed, args.keep)


if __name__ == "__main__":
    main()
