"""Several workers: what fencing costs an append, how fast leases move, and how long a takeover takes.

Figures, one line each (`name: value unit`), on SQLite (temporary file) and, when
AMRORCH_TEST_DATABASE_URL (or AMRORCH_BENCH_DATABASE_URL) is set, on a scratch
PostgreSQL database (dropped after):
- single-event appends per second, unfenced next to fenced (the fence check is one
  more SELECT ... FOR SHARE inside the append's transaction);
- lease acquisitions per second (one lease a call, as a worker claims a goal);
- takeover: one FleetWorker (`--pace max`) runs the lab world and a mission to a sim
  age, then stalls; a second FleetWorker takes the world and the mission over from the
  log (the world restored from its latest WorldSnapshot, the mission folded from its
  recorded ticks; nothing re-run): wall time of its take-up (one `heartbeat`) next to
  the first worker's run to that age, at two ages (it must not grow with age).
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
from orchestrator.runtime.claims import LeasedClaims
from orchestrator.runtime.worker import FleetSource, FleetWorker
from orchestrator.service.goals import GoalIn, accept_goal
from orchestrator.store import ANY_VERSION, open_store
from orchestrator.store.leases import LeaseTable

QUICK = "--quick" in sys.argv
APPENDS = 300 if QUICK else 1000
LEASES = 300 if QUICK else 2000
#: Sim ages (s) at which the first worker stalls and the second takes over.
AGES = (30.0, 90.0) if QUICK else (60.0, 240.0)
TTL = 0.3  # the first worker's lease: it "dies" by not renewing it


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


def shuttle(i: int) -> GoalIn:
    """box_1 between the two workstations: goal i needs goal i - 1 done (one robot, one mission at a time)."""
    destination = ("workstation_2", "workstation_1")[i % 2]
    order = {"order_id": "o1", "component_type": "box", "component": "box_1", "destination": destination}
    return GoalIn.model_validate({"robot": "idmind", "mission_id": f"bench{i:03d}", "orders": [order]})


def takeover(url: str, age: float) -> dict[str, float]:
    """The takeover of the module docstring at sim age `age`: wall times and what was taken over."""
    with open_store(url) as store:
        for i in range(40):  # enough shuttles to keep the robot busy past `age`
            accept_goal(store, shuttle(i), PolicyConfigured())
        stop = threading.Event()
        first = FleetWorker(store, FleetSource("lab"), worker_id="first", claims=LeasedClaims(store, ttl=TTL), pace=0.0)
        started = time.perf_counter()
        first.heartbeat()
        while first.stats.sim_time < age or (not first.drivers and first.stats.sim_time < age + 600):
            first.step(stop)
            # Renew well within the TTL; idle, take up the next shuttle at once (at pace max a wall-clock
            # cadence alone leaves the robot idle for sim minutes, and the age may fall in such a gap).
            if not first.drivers or first.wall() - first._beat >= 0.05:
                first.heartbeat()
        ran = time.perf_counter() - started
        if not first.drivers:
            raise SystemExit(
                f"no mission ran from sim age {age} s to {first.stats.sim_time:.0f} s: nothing to take over"
            )
        time.sleep(TTL + 0.1)  # the first worker "dies": its leases expire unrenewed
        second = FleetWorker(store, FleetSource("lab"), worker_id="second", claims=LeasedClaims(store), pace=0.0)
        started = time.perf_counter()
        second.heartbeat()
        took = time.perf_counter() - started
        if second.world is None or second.stats.missions_resumed != 1:
            raise SystemExit(
                f"the second worker did not take over (world {second.world is not None}, "
                f"missions resumed {second.stats.missions_resumed})"
            )
        # It carries on: a few more steps, no error.
        for _ in range(20):
            second.step(stop)
        events = sum(1 for _ in store.read_all(decode=False))
        second.stop_work()
        return {"ran": ran, "took": took, "sim": first.stats.sim_time, "events": events}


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


def drop(engine: sa.Engine, name: str) -> None:
    with engine.connect() as conn:
        conn.execute(sa.text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))


def scratch_url(dialect: str, folder: Path, tag: str, made: list[tuple[sa.Engine, str]]) -> str:
    """A fresh database for one measurement: a SQLite file in `folder`, or a scratch PostgreSQL database."""
    if dialect == "sqlite":
        return f"sqlite:///{folder / (tag + '.db')}"
    pg = scratch_postgres()
    assert pg is not None
    made.append(pg[1:])
    return pg[0]


def main() -> None:
    configure_logging("warning", "console")
    folder = Path(tempfile.mkdtemp(prefix="amrorch-bench-workers-"))
    dialects = ["sqlite"] + (["postgresql"] if scratch_postgres_url() else [])
    for dialect in dialects:
        made: list[tuple[sa.Engine, str]] = []
        try:
            rounds = [
                (
                    appends(scratch_url(dialect, folder, f"plain{k}", made), False),
                    appends(scratch_url(dialect, folder, f"fenced{k}", made), True),
                )
                for k in range(3)
            ]
            plain, fenced = max(r[0] for r in rounds), max(r[1] for r in rounds)
            print(f"{dialect}_append_unfenced: {plain:,.0f} events/s (1 event/txn, best of 3, alternating)")
            print(f"{dialect}_append_fenced: {fenced:,.0f} events/s ({100 * fenced / plain:.0f} % of unfenced)")
            print(f"{dialect}_lease_acquisitions: {acquisitions(scratch_url(dialect, folder, 'leases', made)):,.0f} /s")
            for age in AGES:
                f = takeover(scratch_url(dialect, folder, f"takeover{age:.0f}", made), age)
                print(
                    f"{dialect}_takeover_at_{age:.0f}s: {f['took']:.2f} s wall (world restored from its snapshot, "
                    f"mission folded, {f['events']} events in the log; peer: the first worker's run to "
                    f"{f['sim']:.0f} s sim took {f['ran']:.2f} s at --pace max)"
                )
        finally:
            for engine, name in made:
                drop(engine, name)
                engine.dispose()


def scratch_postgres_url() -> str | None:
    return os.environ.get("AMRORCH_BENCH_DATABASE_URL") or os.environ.get("AMRORCH_TEST_DATABASE_URL")


if __name__ == "__main__":
    main()
