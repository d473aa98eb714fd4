"""Benchmark: goals accepted per second over HTTP, and POST /goals -> first PlanProduced latency.

A real daemon (uvicorn on loopback, SQLite log in a temporary directory).
Throughput: 8 client threads with keep-alive POST distinct goals to an
`amrorch serve --workers 0` process (acceptance only), next to the peer `accept_goal` called
directly on the store (what HTTP costs). Latency: goals posted one at a time
to a daemon with its worker in fast-forward; the clock stops when the
mission's first PlanProduced arrives on GET /events/stream (box_1 shuttles
between two workstations, each mission's simulation started where the log left it).
Sustained: the 10-robot lab fleet (`orchestrator.runtime.lab_fleet`: one world, one
clock) driven by a real FleetWorker in this process at `--pace max` for one simulated
hour, each robot given its next shuttle goal (`accept_goal`) when its last one ends;
every event stored: events and bytes per robot-hour, bytes per event, database size.
Prints one line per figure: `name: value unit`. `--only sustained` runs one group;
`--quick` runs every group small (300 goals, 3 missions, 5 sim minutes).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import httpx
import sqlalchemy as sa

from orchestrator.knowledge.world import WorldModel
from orchestrator.log import configure_logging
from orchestrator.logfile import export_lines, import_lines, parse_lines
from orchestrator.runtime.lab_fleet import fleet_names, load_fleet_world, write_fleet_scenario
from orchestrator.runtime.worker import FleetSource, FleetWorker
from orchestrator.service.config import load_config
from orchestrator.service.goals import GoalIn, accept_goal
from orchestrator.service.server import Daemon
from orchestrator.store import open_store

GOALS = 3000
CLIENTS = 8
LATENCY_MISSIONS = 15
FLEET = 10
SUSTAINED_SIM_SECONDS = 3600.0
GOAL = {
    "robot": "idmind",
    "orders": [{"order_id": "o1", "component_type": "box", "component": "box_1", "destination": "workstation_1"}],
}


def start(db_url: str, workers: int) -> tuple[Daemon, threading.Thread]:
    daemon = Daemon(
        load_config(
            environ={},
            overrides={"database.url": db_url, "http.port": 0, "workers.count": workers, "fleet.pace": 0.0},
        )
    )
    thread = threading.Thread(target=daemon.serve, daemon=True)
    thread.start()
    while not daemon.server.started:
        time.sleep(0.01)
    return daemon, thread


def http_throughput(directory: Path) -> float:
    # The daemon in its own process, as deployed: client and server do not share a GIL.
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    command = [
        str(Path(sys.executable).parent / "amrorch"),
        "serve",
        "--workers",
        "0",
        "--port",
        str(port),
        "--db",
        f"sqlite:///{directory / 'accept.db'}",
    ]
    daemon = subprocess.Popen(
        command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=dict(os.environ, AMRORCH_LOG_LEVEL="warning")
    )
    url = f"http://127.0.0.1:{port}"
    try:
        for _ in range(600):
            try:
                httpx.get(f"{url}/healthz").raise_for_status()
                break
            except httpx.TransportError:
                time.sleep(0.1)
        return _post_goals(url)
    finally:
        daemon.send_signal(signal.SIGTERM)
        daemon.wait(60)


def _post_goals(url: str) -> float:
    per_client = GOALS // CLIENTS
    failures: list[int] = []

    def client(index: int) -> None:
        with httpx.Client(base_url=url, timeout=30) as http:
            for i in range(per_client):
                response = http.post("/goals", json=GOAL, headers={"Idempotency-Key": f"c{index}-{i}"})
                if response.status_code != 201:
                    failures.append(response.status_code)

    threads = [threading.Thread(target=client, args=(i,)) for i in range(CLIENTS)]
    started = time.perf_counter()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    elapsed = time.perf_counter() - started
    if failures:
        raise SystemExit(f"{len(failures)} goals refused: {sorted(set(failures))}")
    return per_client * CLIENTS / elapsed


def direct_throughput(directory: Path) -> float:
    store = open_store(f"sqlite:///{directory / 'direct.db'}")
    goal, policy = GoalIn.model_validate(GOAL), load_config(environ={}).policy.event()
    started = time.perf_counter()
    for i in range(GOALS):
        accept_goal(store, goal, policy, f"d{i}")
    elapsed = time.perf_counter() - started
    store.close()
    return GOALS / elapsed


def plan_latency(directory: Path) -> list[float]:
    daemon, thread = start(f"sqlite:///{directory / 'latency.db'}", workers=1)
    url = f"http://127.0.0.1:{daemon.port}"
    seen: dict[str, float] = {}
    done: dict[str, threading.Event] = {}

    def listen() -> None:
        with httpx.stream("GET", f"{url}/events/stream", timeout=None) as response:
            event = None
            for line in response.iter_lines():
                if line.startswith("event: "):
                    event = line[7:]
                elif line.startswith("data: ") and event in ("PlanProduced", "MissionCompleted", "MissionAborted"):
                    mission = json.loads(line[6:])["metadata"]["correlation_id"]
                    if event == "PlanProduced":
                        seen.setdefault(mission, time.perf_counter())
                    else:
                        done.setdefault(mission, threading.Event()).set()

    threading.Thread(target=listen, daemon=True).start()
    latencies = []
    with httpx.Client(base_url=url, timeout=30) as http:
        for i in range(LATENCY_MISSIONS):
            mission = f"lat{i}"
            finished = done.setdefault(mission, threading.Event())
            sent = time.perf_counter()
            # box_1 shuttles between two workstations, so every mission has a plan to make and drive.
            order = dict(GOAL["orders"][0], destination=("workstation_2", "workstation_1")[i % 2])
            http.post("/goals", json=dict(GOAL, mission_id=mission, orders=[order])).raise_for_status()
            if not finished.wait(120):
                raise SystemExit(f"mission {mission} did not finish")
            latencies.append(seen[mission] - sent)
    daemon.shutdown()
    thread.join(30)
    return latencies


def sustained(directory: Path, robots: int, sim_seconds: float, pg_url: str | None) -> dict[str, float]:
    """The fleet run of the module docstring; its figures."""
    db = directory / "sustained.db"
    store = open_store(f"sqlite:///{db}")
    names = fleet_names(robots)
    load_fleet_world(store, names)
    scenario = write_fleet_scenario(directory, names)
    worker = FleetWorker(store, FleetSource(str(scenario), seed=1), pace=0.0)
    policy = dataclasses.replace(load_config(environ={}).policy.event(), max_sim_time=sim_seconds + 1800.0)
    # Robot k shuttles its own box between workstations 2 and 1: no two robots want one component.
    box = {r: f"box_ws2_{k:02d}" for k, r in enumerate(names, start=1)}
    trips = {r: 0 for r in names}
    robot_of: dict[str, str] = {}

    def post(robot: str) -> None:
        trips[robot] += 1
        mission = f"{robot}-{trips[robot]}"
        order = {
            "order_id": "o1",
            "component_type": "box",
            "component": box[robot],
            "destination": ("workstation_1", "workstation_2")[(trips[robot] - 1) % 2],
        }
        accept_goal(store, GoalIn.model_validate({"robot": robot, "orders": [order], "mission_id": mission}), policy)
        robot_of[mission] = robot

    stop = threading.Event()
    started = time.perf_counter()
    for r in names:
        post(r)
    worker.heartbeat()
    position, outcomes = 1, {"completed": 0, "aborted": 0}
    # One world, one clock: every robot's hour is the fleet's hour. A robot's next goal is given when
    # its last one ends, until the shift's end; then the missions still running are driven to their end.
    while worker.loop.now < sim_seconds or worker.drivers:
        worker.step(stop)
        ended = []
        for r in store.read_all(position, decode=False):
            position = r.position + 1
            if r.event_type in ("MissionCompleted", "MissionAborted"):
                outcomes["completed" if r.event_type == "MissionCompleted" else "aborted"] += 1
                ended.append(robot_of[r.stream_id.removeprefix("mission-")])
        for robot in ended:
            if worker.loop.now < sim_seconds:
                post(robot)
        if ended or worker.wall() - worker._beat >= worker.heartbeat_every:
            worker.heartbeat()  # takes up the goals just given
        if worker.loop.now > sim_seconds + 1800.0:
            raise SystemExit(f"missions still running half an hour after the shift: {sorted(worker.drivers)}")
    wall = time.perf_counter() - started
    sim = worker.loop.now
    worker.stop_work()
    records = store.read_all(decode=False)
    stats = store.stats()
    # What a mission taken over pays to rebuild its robot's world model from the whole log, by the end.
    fold_started = time.perf_counter()
    WorldModel.from_store(store)
    fold = time.perf_counter() - fold_started
    store.close()
    payload_bytes = sum(len(json.dumps(r.payload, separators=(",", ":"))) for r in records)
    robot_hours = robots * sim / 3600.0
    figures = {
        "events": len(records),
        "robot_hours": robot_hours,
        "sim": sim,
        "wall": wall,
        "missions": sum(trips.values()),
        **outcomes,
        "fold": fold,
        "events_per_robot_hour": len(records) / robot_hours,
        "db_bytes": sum(p.stat().st_size for p in directory.glob(f"{db.name}*")),
        "payload_bytes_per_event": payload_bytes / len(records),
        "bytes_per_robot_hour": payload_bytes / robot_hours,
        "ticks": stats.by_type.get("TreeTicked", 0),
        "poses": stats.by_type.get("ObservationRecorded", 0),
        "snapshots": stats.by_type.get("WorldSnapshot", 0),
    }
    figures["db_bytes_per_event"] = figures["db_bytes"] / len(records)
    if pg_url:
        figures["pg_bytes"] = postgres_size(pg_url, records)
    return figures


def postgres_size(admin_url: str, records) -> int:
    """pg_total_relation_size of `events` after importing the log into a scratch database (then dropped)."""
    admin = sa.make_url(admin_url).set(drivername="postgresql+psycopg")
    name = f"amrorch_bench_{os.getpid()}"
    engine = sa.create_engine(admin, isolation_level="AUTOCOMMIT")
    with engine.connect() as conn:
        conn.execute(sa.text(f'CREATE DATABASE "{name}"'))
    try:
        url = admin.set(database=name).render_as_string(hide_password=False)
        with open_store(url) as pg:
            import_lines(pg, parse_lines(export_lines(records), "sustained log"), "sustained log")
            with pg.engine.connect() as conn:  # type: ignore[attr-defined]
                return int(conn.execute(sa.text("SELECT pg_total_relation_size('events')")).scalar_one())
    finally:
        with engine.connect() as conn:
            conn.execute(sa.text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))
        engine.dispose()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", choices=("goals", "latency", "sustained"), help="run one group of figures")
    parser.add_argument("--quick", action="store_true", help="every group, small")
    parser.add_argument("--robots", type=int, default=FLEET, help="sustained: fleet size")
    parser.add_argument(
        "--sim-seconds",
        type=float,
        default=SUSTAINED_SIM_SECONDS,
        help="sustained: simulated seconds the fleet keeps shuttling",
    )
    parser.add_argument(
        "--pg",
        default=os.environ.get("AMRORCH_BENCH_DATABASE_URL") or os.environ.get("AMRORCH_TEST_DATABASE_URL"),
        help="sustained: also the PostgreSQL size of the log, imported into a scratch database "
        "(admin URL; default AMRORCH_BENCH_DATABASE_URL, else AMRORCH_TEST_DATABASE_URL)",
    )
    args = parser.parse_args()
    if args.quick:
        global GOALS, LATENCY_MISSIONS
        GOALS, LATENCY_MISSIONS, args.sim_seconds = 320, 3, min(args.sim_seconds, 300.0)
    configure_logging("warning", "console")
    with tempfile.TemporaryDirectory() as tmp:
        directory = Path(tmp)
        if args.only in (None, "goals"):
            http = http_throughput(directory)
            direct = direct_throughput(directory)
            print(f"service_goals_accepted_http: {http:.0f} goals/s (target >= 500; SQLite, {CLIENTS} clients)")
            print(f"service_goals_accepted_direct_peer: {direct:.0f} goals/s (accept_goal without HTTP)")
            print(f"service_http_overhead_ratio: {direct / http:.2f} x")
        if args.only in (None, "latency"):
            latencies = sorted(plan_latency(directory))
            p99 = latencies[min(len(latencies) - 1, round(0.99 * (len(latencies) - 1)))]
            print(
                f"service_post_to_first_plan_median: {statistics.median(latencies) * 1000:.0f} ms "
                f"({len(latencies)} missions, fast-forward, lab)"
            )
            print(f"service_post_to_first_plan_p99: {p99 * 1000:.0f} ms")
        if args.only in (None, "sustained"):
            print_sustained(sustained(directory, args.robots, args.sim_seconds, args.pg), args.robots)


def print_sustained(f: dict[str, float], robots: int) -> None:
    where = f"{robots} robots, {f['robot_hours']:.2f} robot-hours, {f['missions']} missions"
    print(f"service_sustained_events_per_robot_hour: {f['events_per_robot_hour']:.0f} events/robot-h ({where})")
    print(
        f"service_sustained_events: {f['events']} events ({f['ticks']} TreeTicked, {f['poses']} "
        f"ObservationRecorded; {f['completed']} missions completed, {f['aborted']} aborted)"
    )
    print(f"service_sustained_payload_bytes_per_event: {f['payload_bytes_per_event']:.0f} B (JSON payload)")
    print(f"service_sustained_sqlite_bytes_per_event: {f['db_bytes_per_event']:.0f} B (file / events)")
    print(f"service_sustained_sqlite_size: {f['db_bytes'] / 1e6:.1f} MB")
    if "pg_bytes" in f:
        print(
            f"service_sustained_postgres_size: {f['pg_bytes'] / 1e6:.1f} MB "
            f"(pg_total_relation_size('events'), {f['pg_bytes'] / f['events']:.0f} B/event)"
        )
    print(
        f"service_sustained_bytes_per_robot_hour: {f['bytes_per_robot_hour'] / 1000:.0f} kB (JSON payloads; "
        f"{f['snapshots']} WorldSnapshot events)"
    )
    print(
        f"service_sustained_wall_time: {f['wall']:.0f} s for {f['sim']:.0f} s sim (--pace max, one FleetWorker, SQLite)"
    )
    print(
        f"service_sustained_world_fold_at_end: {f['fold']:.1f} s (WorldModel.from_store over the whole log: "
        "what resuming a mission taken over costs by the end)"
    )
    print(f"service_sustained_speedup: {f['sim'] / f['wall']:.0f} x real time")


if __name__ == "__main__":
    main()
