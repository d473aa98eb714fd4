"""Replay-verify speed on a log of >= 100k events, next to plain `read_all` of the same log.

Builds one SQLite log by running case study 4.1 again and again (the lab restocked
between missions by a WorldLoaded event), with the simulator sampling the robot's
pose every 0.1 s instead of every 1 s so a mission holds several hundred events;
then times `store.read_all()` and `orchestrator.replay.verify(store)` (which reads
the log itself, folds it and re-ticks every mission's tree, counting without running
the ticks that repeat a settled one), then the same verify in one process per core
(`verify_in_processes`, as `amrorch replay --all --verify --jobs N`), whose peer is the
machine's own ceiling: a CPU-bound loop in as many processes (a shared VM's cores rarely give
N times one). Figures are noisy on a shared machine.
Usage: python ops/bench/replay.py [EVENTS] [--db PATH] [--jobs N]
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from figures import figure

from orchestrator.knowledge.bootstrap import lab_world_event
from orchestrator.knowledge.rules import RecoveryRules
from orchestrator.log import configure_logging
from orchestrator.replay import verify
from orchestrator.replay.parallel import verify_in_processes
from orchestrator.resources import data_path
from orchestrator.runtime.cases import case_4_1, run_case
from orchestrator.store import ANY_VERSION, open_store


def build_log(url: str, events: int, folder: Path) -> int:
    """Run case 4.1 until the log holds `events` events; returns the number of missions."""
    scenario = folder / "dense_poses.yaml"
    scenario.write_text(f"name: dense_poses\nbase: {data_path('domains', 'lab', 'case_4_1.yaml')}\npose_period: 0.1\n")
    missions = 0
    with open_store(url) as store:
        while store.last_position() < events:
            if missions:
                store.append("world", [lab_world_event()], ANY_VERSION, sim_time=0.0)
            run_case(replace(case_4_1(f"m{missions:04d}"), scenario=str(scenario)), store)
            missions += 1
    return missions


def _spin(n: int) -> int:
    total = 0
    for i in range(n):
        total += i * i
    return total


def machine_speedup(jobs: int, n: int = 3_000_000, rounds: int = 3) -> float:
    """The machine's own ceiling for `jobs` processes: a CPU-bound loop run `jobs` times in one
    process against once in each of `jobs` forked ones (best of `rounds`, interleaved)."""
    if jobs < 2:
        return 1.0
    context = multiprocessing.get_context("fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn")
    best = 0.0
    with context.Pool(jobs) as pool:
        for _ in range(rounds):
            started = time.perf_counter()
            for _ in range(jobs):
                _spin(n)
            serial = time.perf_counter() - started
            started = time.perf_counter()
            pool.map(_spin, [n] * jobs)
            best = max(best, serial / (time.perf_counter() - started))
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("events", nargs="?", type=int, default=100_000)
    parser.add_argument("--db", help="an existing log to measure (else one is built in a temporary folder)")
    parser.add_argument("--quick", action="store_true", help="a log of about 3,000 events")
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="processes of the parallel verify")
    args = parser.parse_args()
    if args.quick:
        args.events = 3000
    configure_logging("error", "console")
    with tempfile.TemporaryDirectory() as tmp:
        url = f"sqlite:///{args.db}" if args.db else f"sqlite:///{Path(tmp) / 'log.db'}"
        if not args.db:
            started = time.perf_counter()
            missions = build_log(url, args.events, Path(tmp))
            print(f"replay_log_build: {time.perf_counter() - started:.1f} s ({missions} missions)")
        rules = RecoveryRules.load()
        with open_store(url) as store:
            started = time.perf_counter()
            records = store.read_all()
            read_seconds = time.perf_counter() - started
            n = len(records)
            del records
            started = time.perf_counter()
            reports = verify(store, rules=rules)
            verify_seconds = time.perf_counter() - started
        started = time.perf_counter()
        parallel = verify_in_processes(url, args.jobs)
        jobs_seconds = time.perf_counter() - started
    ceiling = machine_speedup(args.jobs)
    identical = sum(r.identical for r in reports)
    decisions = sum(r.decisions for r in reports)
    skipped = sum(r.skipped_ticks for r in reports)
    print(f"replay_log_events: {n} events")
    print(f"replay_missions_identical: {identical}/{len(reports)} missions ({decisions} decisions compared)")
    print(f"replay_settled_ticks_skipped: {skipped} ticks")
    assert [r.describe() for r in parallel] == [r.describe() for r in reports], "the parallel verify disagrees"
    figure("read_all_speed", n / read_seconds, "events/s", note="store.read_all of the same log")
    figure(
        "replay_verify_speed",
        n / verify_seconds,
        "events/s",
        note=f"one process, {len(reports)} missions, {n / len(reports):.0f} events each",
        at_least=50_000,
    )
    figure("replay_verify_vs_read_all", read_seconds / verify_seconds, "ratio", at_least=0.5)
    figure(
        f"replay_verify_jobs_{args.jobs}_speed",
        n / jobs_seconds,
        "events/s",
        note=f"{verify_seconds / jobs_seconds:.2f}x one process, {os.cpu_count()} cores; the machine's own "
        f"ceiling, a CPU-bound loop in {args.jobs} processes: {ceiling:.2f}x",
        at_least=0.8 * args.jobs,
        compare=verify_seconds / jobs_seconds,
        target_unit="x one process",
    )


if __name__ == "__main__":
    main()
