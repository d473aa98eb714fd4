"""A long-lived world model's lookups after many value replacements, next to a fresh model's.

A worker's or the world owner's `WorldModel` lives as long as the process and takes in every
pose and battery report: each replaced value removes a quad from its pyoxigraph graph. The
bench feeds the lab world N pose reports, reading the robot after each (so every report is
written), then times a read of the robot's state and of its battery (index probes), and the
components answer asked again (a SPARQL query), against the same reads on a model that took
one report (the peer). `--no-rebuild` shows what the reads cost when the graph is never
rebuilt (pyoxigraph keeps every removed quad in the chains its lookups walk).
Usage: python ops/bench/world_model.py [--reports 50000] [--no-rebuild]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from figures import figure

from orchestrator import events as ev
from orchestrator.knowledge import world as world_module
from orchestrator.knowledge.world import WorldModel


def _pose(i: int) -> ev.ObservationRecorded:
    return ev.ObservationRecorded("sim", "pose", {"robot": "idmind", "x": 0.001 * i, "y": 2.0, "battery": 0.5})


def fed(reports: int) -> WorldModel:
    """The lab world after `reports` pose reports, each written by a read of the robot."""
    world = WorldModel.lab()
    for i in range(reports):
        world.apply(_pose(i), 2 + i)
        world.robot("idmind")
    return world


def per_read_us(world: WorldModel, read, rounds: int = 2_000) -> float:
    """Microseconds of one `read(world)`, every kept answer dropped before it (best of three runs)."""
    best = float("inf")
    for _ in range(3):
        started = time.perf_counter()
        for _ in range(rounds):
            world._robots.clear()
            world._values.clear()
            world._components.value = None
            read(world)
        best = min(best, (time.perf_counter() - started) / rounds * 1e6)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reports", type=int, default=50_000)
    parser.add_argument("--no-rebuild", action="store_true", help="never rebuild the graph (what it costs)")
    args = parser.parse_args()
    if args.no_rebuild:
        world_module._REBUILD_AFTER = 10**12
    started = time.perf_counter()
    old, fresh = fed(args.reports), fed(1)
    feed_seconds = time.perf_counter() - started
    reads = {
        "robot_state": lambda w: w.robot("idmind"),
        "battery": lambda w: w.battery("idmind"),
        "components_query": lambda w: w.components(),
    }
    for name, read in reads.items():
        ours, peer = per_read_us(old, read, 500 if args.no_rebuild else 2_000), per_read_us(fresh, read)
        figure(
            f"world_model_{name}_after_{args.reports}_reports",
            ours,
            "us",
            note=f"{ours / peer:.2f}x a fresh model's {peer:.1f} us; {old.rebuilds} rebuilds",
            at_most=1.5,
            compare=ours / peer,
            target_unit="x a fresh model",
        )
    figure("world_model_pose_reports_per_s", args.reports / feed_seconds, "reports/s", note="applied and read")


if __name__ == "__main__":
    main()
