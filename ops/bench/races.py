"""Races for boxes: the forty-order lab workload with every mission as if on a worker of its own.

Ten robots of the lab fleet (`orchestrator.runtime.lab_fleet`) take forty orders, robot
i % 10 bringing "a box" (the planner and recovery choose which) to workstation_1 or
workstation_2 in turn, in one FleetWorker at `--pace max` on SQLite. Two runs:
- `lockstep` (the peer): one worker, where each mission sees the reservations of the
  missions ticked before it in the same step;
- `per_mission_workers`: each mission's tick is written only after every mission of
  the step ticked, as when each runs on a worker of its own and all decide at the same
  instant; so missions plan for the same box and the earlier reservation keeps it.
Figures, one line each per run: orders completed (target: all), aborted with each
reason, the sim time of the last end, wall time. The robots a mission's abort takes out
of service are not returned (no operator here), so their later orders do not end: the
run stops at `--limit` sim seconds.
Usage: python ops/bench/races.py [--robots 10] [--orders 40] [--limit 8000]
"""

from __future__ import annotations

import argparse
import re
import tempfile
import threading
import time
from collections import Counter
from pathlib import Path

from figures import figure

from orchestrator.events import PolicyConfigured
from orchestrator.log import configure_logging
from orchestrator.runtime.lab_fleet import fleet_names, load_fleet_world, write_fleet_scenario
from orchestrator.runtime.worker import FleetSource, FleetWorker
from orchestrator.service.goals import GoalIn, accept_goal
from orchestrator.store import open_store

ENDS = ("MissionCompleted", "MissionAborted")


def run(robots: int, orders: int, limit: float, per_mission_workers: bool) -> tuple[Counter, float, float]:
    """(ends by outcome, sim time of the last end, wall seconds) of one run."""
    with tempfile.TemporaryDirectory() as tmp:
        store = open_store(f"sqlite:///{Path(tmp) / 'log.db'}")
        names = fleet_names(robots)
        load_fleet_world(store, names)
        scenario = write_fleet_scenario(Path(tmp), names)
        for i in range(orders):
            destination = ("workstation_1", "workstation_2")[(i // robots) % 2]
            goal = {"robot": names[i % robots], "mission_id": f"m{i:02d}",
                    "orders": [{"order_id": "o1", "component_type": "box", "destination": destination}]}  # fmt: skip
            accept_goal(store, GoalIn.model_validate(goal), PolicyConfigured())
        worker = FleetWorker(store, FleetSource(str(scenario)), pace=0.0)
        write, deferred = worker.loop.writer, []
        if per_mission_workers:
            worker.loop.writer = lambda driver, batches, command_id: deferred.append((driver, batches, command_id))
        stop = threading.Event()
        started = time.perf_counter()
        worker.heartbeat()
        ended = 0
        steps = 0
        while ended < orders and worker.stats.sim_time < limit:
            worker.step(stop)
            for tick in deferred:
                write(*tick)
            deferred.clear()
            steps += 1
            if steps % 50 == 0:
                worker.heartbeat()
                ended = sum(1 for r in store.read_all(decode=False) if r.event_type in ENDS)
        wall = time.perf_counter() - started
        records = [r for r in store.read_all(decode=False) if r.event_type in ENDS]
        store.close()
    outcomes = Counter("completed" if r.event_type == "MissionCompleted" else r.payload["reason"] for r in records)
    last = max((r.sim_time or 0.0 for r in records), default=0.0)
    return outcomes, last, wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--robots", type=int, default=10)
    parser.add_argument("--orders", type=int, default=40)
    parser.add_argument("--limit", type=float, default=8000.0, help="sim seconds before the run stops")
    args = parser.parse_args()
    configure_logging(level="warning")
    for name, per_mission in (("lockstep", False), ("per_mission_workers", True)):
        outcomes, last, wall = run(args.robots, args.orders, args.limit, per_mission)
        completed = outcomes.pop("completed", 0)
        figure(f"races.{name}.completed", completed, f"of {args.orders}", at_least=args.orders)
        for reason, count in sorted(outcomes.items()):
            slug = re.sub(r"[^a-z0-9]+", "_", reason.lower()).strip("_")
            figure(f"races.{name}.aborted.{slug}", count, "orders", note=reason)
        figure(f"races.{name}.not_ended", args.orders - completed - sum(outcomes.values()), "orders")
        figure(f"races.{name}.last_end", last, "s sim")
        figure(f"races.{name}.wall", wall, "s")


if __name__ == "__main__":
    main()
