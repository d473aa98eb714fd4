"""A worker that starts on an old log: its index from the whole log against the newest index checkpoint.

The log is an 8-hour shift of 20 robots on the warehouse (`fleet.py`'s, built here
with `--hours`, or an earlier one given with `--log`, which is copied, never changed).
Figures, one line each, the peer in the same run:
- the log read alone (`read_all`, decoded), for scale;
- a worker's first heartbeat with the world left to another worker, so that it builds
  its index and nothing else: folding the whole log (the peer; no checkpoint kept) and
  restoring the checkpoint written by the first (target: not growing with the log's
  age; both are printed with the log's size);
- the checkpoint: its encode + write time and its size;
- a mission taken over: its robot's world model at the log's end, folded from the
  log's start (`WorldModel.from_store`, the peer) and from the checkpoint
  (`fleet_index.world_at`, as a mission taken over gets it);
- the first heartbeat with the world (its snapshot restored too), from the checkpoint,
  and the halt after it (a snapshot and a checkpoint written).
Usage: python ops/bench/cold_start.py [--log PATH] [--hours 8] [--robots 20] [--orders 480]
"""

from __future__ import annotations

import argparse
import contextlib
import io
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

import sqlalchemy as sa

sys.path.insert(0, str(Path(__file__).resolve().parent))
from figures import figure

from orchestrator.knowledge.world import WorldModel
from orchestrator.log import configure_logging
from orchestrator.runtime.fleet_index import CHECKPOINT, world_at
from orchestrator.runtime.worker import FleetSource, FleetWorker
from orchestrator.store import open_store
from orchestrator.store.checkpoints import CheckpointTable

SCENARIO = "warehouse"


def _timed(work, repeat: int = 3) -> float:
    times = []
    for _ in range(repeat):
        began = time.perf_counter()
        work()
        times.append(time.perf_counter() - began)
    return statistics.median(times)


def _worker(store, host_world: bool) -> FleetWorker:
    return FleetWorker(store, FleetSource(SCENARIO, 1), pace=0.0, host_world=host_world, worker_id="bench")


def _facts(world: WorldModel) -> list[bytes]:
    return sorted(world.facts().splitlines())  # the same facts may come out in another order


def run(log: Path) -> None:
    store = open_store(f"sqlite:///{log}")
    table = CheckpointTable(store)
    with store.engine.begin() as conn:
        conn.execute(sa.text("DELETE FROM checkpoints"))
    last = store.last_position()
    size_mb = log.stat().st_size / 1e6
    figure("cold_start_log_events", last, "events", note=f"{size_mb:.1f} MB of SQLite")
    read = _timed(store.read_all)
    figure("cold_start_read_all", read, "s", note=f"{last / read:,.0f} events/s, decoded")

    def full() -> FleetWorker:
        worker = _worker(store, host_world=False)
        worker.heartbeat()
        return worker

    full_s = _timed(full)
    folded = full()
    began = time.perf_counter()
    data = folded.index.encode()
    table.put(CHECKPOINT, folded.index.position, data)
    write_s = time.perf_counter() - began
    figure("cold_start_checkpoint_size", len(data) / 1000, "kB")
    figure("cold_start_checkpoint_write", write_s * 1000, "ms", note="encoded and written")

    def restored() -> FleetWorker:
        worker = _worker(store, host_world=False)
        worker.heartbeat()
        assert worker.index.position == folded.index.position, "the checkpoint was not restored"
        return worker

    restored_s = _timed(restored)
    same = restored().index.encode() == data
    figure(
        "cold_start_index_from_checkpoint", restored_s, "s",
        note=f"peer, folding the whole log: {full_s:.2f} s, {full_s / restored_s:.1f}x; the same index: {same}",
    )  # fmt: skip
    robot = sorted(folded.index.worlds.models)[0]
    peer = _timed(lambda: WorldModel.from_store(store, last, robots=(robot,)))
    fast = _timed(lambda: world_at(store, last, robot))
    same_world = _facts(world_at(store, last, robot)) == _facts(WorldModel.from_store(store, last, robots=(robot,)))
    figure(
        "cold_start_mission_world_from_checkpoint", fast * 1000, "ms",
        note=f"peer, from the log's start: {peer * 1000:.0f} ms; {robot} at position {last}; the same world: {same_world}",
    )  # fmt: skip

    def with_world() -> None:
        worker = _worker(store, host_world=True)
        worker.heartbeat()
        assert worker.world is not None
        worker.stop_work()
        with store.engine.begin() as conn:  # its halt wrote a checkpoint: keep the one measured
            conn.execute(sa.text("DELETE FROM checkpoints WHERE position <> :p"), {"p": folded.index.position})

    figure(
        "cold_start_with_world",
        _timed(with_world),
        "s",
        note="the index from the checkpoint, the world's newest snapshot, and the halt that writes one",
    )
    store.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--log", type=Path, help="a shift's SQLite log (fleet.py --keep); copied, not changed")
    parser.add_argument("--hours", type=float, default=8.0)
    parser.add_argument("--robots", type=int, default=20)
    parser.add_argument("--orders", type=int, default=480)
    args = parser.parse_args()
    configure_logging("warning")
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "shift.db"
        if args.log is not None:
            shutil.copyfile(args.log, log)
        else:
            from fleet import run as shift

            with contextlib.redirect_stdout(io.StringIO()):  # the shift's own figures are fleet.py's
                shift(args.robots, args.hours, args.orders, 1, keep=log)
        run(log)


if __name__ == "__main__":
    main()
