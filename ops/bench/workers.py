"""Several workers: what fencing costs an append, how fast leases move, and how long a takeover takes.

Figures, one line each (`name: value unit`), on SQLite (temporary file) and, when
AMRORCH_TEST_DATABASE_URL (or AMRORCH_BENCH_DATABASE_URL) is set, on a scratch
PostgreSQL database:
- single-event appends per second, unfenced next to fenced (the fence check is one
  more SELECT ... FOR SHARE inside the append's transaction);
- lease acquisitions per second (one lease a call, as a worker claims a goal);
- resume: a mission run to near its end by one worker, then re-made from the log by
  another (`replay.resume.resume_runner`): wall time of the original run and of the
  re-run, and the re-run's speed in simulated seconds per wall second.
Usage: python ops/bench/workers.py [--quick]
"""

from __future__ import annotations

import os
import sys
import tempfile
import threading
import time
import uuid
from pathlib import Path

import sqlalchemy as sa

from orchestrator.events import PolicyConfigured, WorkerHeartbeat
from orchestrator.log import configure_logging
from orchestrator.mission.simulation import SimulatedFleet
from orchestrator.replay.resume import resume_runner
from orchestrator.service.goals import GoalIn, accept_goal
from orchestrator.service.worker import LeasedClaims, MissionWorker
from orchestrator.store import ANY_VERSION, open_store
from orchestrator.store.leases import LeaseTable

QUICK = "--quick" in sys.argv
APPENDS = 300 if QUICK else 1000
LEASES = 300 if QUICK else 2000


def appends(url: str, fenced: bool) -> float:
    with open_store(url) as store:
        fence = None
        if fenced:
            [taken] = LeaseTable(store).acquire("bench", ["bench:fence"], ttl=3600)
            fence = taken.lease.fence
        event = WorkerHeartbeat("bench")
        started = time.perf_counter()
        for _ in range(APPENDS):
            store.append(f"bench-{'fenced' if fenced else 'plain'}", [event], ANY_VERSION, fence=fence)
        return APPENDS / (time.perf_counter() - started)


def acquisitions(url: str) -> float:
    with open_store(url) as store:
        table = LeaseTable(store)
        started = time.perf_counter()
        for i in range(LEASES):
            table.acquire("bench", [f"mission:l{i}"], ttl=60)
        return LEASES / (time.perf_counter() - started)


def takeover(url: str) -> tuple[float, float, int, float]:
    """(first run wall s, re-run wall s, events re-made, sim s) for one mission stopped 100 sim s in."""
    goal = GoalIn.model_validate(
        {
            "robot": "idmind",
            "mission_id": "bench",
            "orders": [
                {"order_id": "o1", "component_type": "box", "component": "box_1", "destination": "workstation_1"}
            ],
        }
    )
    with open_store(url) as store:
        accept_goal(store, goal, PolicyConfigured())
        fleet = SimulatedFleet("lab", seed=1)
        worker = MissionWorker(store, fleet, worker_id="first", claims=LeasedClaims(store, ttl=0.01))
        stop = threading.Event()
        started = time.perf_counter()
        worker.discover()
        runner = worker.running["bench"]
        while runner.ctx.state.outcome is None and runner.adapter.now() < 100.0:
            worker.tick_round(stop)
        original = time.perf_counter() - started
        time.sleep(0.05)  # the first worker "dies": its lease expires
        [taken] = LeaseTable(store).acquire("second", ["mission:bench"], ttl=60)
        started = time.perf_counter()
        again = resume_runner(store, "bench", taken.lease.fence)
        return original, time.perf_counter() - started, again.store.remade, again.adapter.now()


def scratch_postgres() -> tuple[str, sa.Engine, str] | None:
    base = os.environ.get("AMRORCH_BENCH_DATABASE_URL") or os.environ.get("AMRORCH_TEST_DATABASE_URL")
    if not base:
        return None
    admin = sa.make_url(base)
    name = f"amrorch_bench_{uuid.uuid4().hex[:8]}"
    engine = sa.create_engine(admin, isolation_level="AUTOCOMMIT")
    with engine.connect() as conn:
        conn.execute(sa.text(f'CREATE DATABASE "{name}"'))
    return admin.set(database=name).render_as_string(hide_password=False), engine, name


def main() -> None:
    configure_logging("warning", "console")
    folder = Path(tempfile.mkdtemp(prefix="amrorch-bench-workers-"))
    urls = {"sqlite": lambda tag: f"sqlite:///{folder / (tag + '.db')}"}
    pg = scratch_postgres()
    if pg is not None:
        pg_url, engine, name = pg
        urls["postgresql"] = lambda tag: pg_url
    try:
        for dialect, url_for in urls.items():
            rounds = [(appends(url_for("plain"), False), appends(url_for("fenced"), True)) for _ in range(3)]
            plain, fenced = max(r[0] for r in rounds), max(r[1] for r in rounds)
            print(f"{dialect} append 1 event/txn unfenced: {plain:,.0f} events/s (best of 3, alternating)")
            print(
                f"{dialect} append 1 event/txn fenced: {fenced:,.0f} events/s ({100 * fenced / plain:.0f} % of unfenced)"
            )
            print(f"{dialect} lease acquisitions: {acquisitions(url_for('leases')):,.0f} /s")
            original, rerun, events, sim = takeover(url_for("takeover"))
            print(f"{dialect} mission to {sim:.0f} s sim, first run: {original:.2f} s wall")
            print(
                f"{dialect} takeover re-run of it: {rerun:.2f} s wall ({sim / rerun:,.0f}x real time, "
                f"{events} events re-made, {100 * rerun / original:.0f} % of the first run)"
            )
    finally:
        if pg is not None:
            with engine.connect() as conn:
                conn.execute(sa.text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))


if __name__ == "__main__":
    main()
