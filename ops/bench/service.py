"""Benchmark: goals accepted per second over HTTP, and POST /goals -> first PlanProduced latency.

A real daemon (uvicorn on loopback, SQLite log in a temporary directory).
Throughput: 8 client threads with keep-alive POST distinct goals to an
`amrorch serve --workers 0` process (acceptance only), next to the peer `accept_goal` called
directly on the store (what HTTP costs). Latency: goals posted one at a time
to a daemon with its worker in fast-forward; the clock stops when the
mission's first PlanProduced arrives on GET /events/stream (box_1 shuttles
between two workstations, one simulation carried on from mission to mission).
Prints one line per figure: `name: value unit`.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import statistics
import tempfile
import threading
import time
from pathlib import Path

import httpx

from orchestrator.log import configure_logging
from orchestrator.service.config import load_config
from orchestrator.service.goals import GoalIn, accept_goal
from orchestrator.service.server import Daemon
from orchestrator.store import open_store

GOALS = 3000
CLIENTS = 8
LATENCY_MISSIONS = 15
GOAL = {"robot": "idmind", "orders": [{"order_id": "o1", "component_type": "box", "component": "box_1",
                                       "destination": "workstation_1"}]}


def start(db_url: str, workers: int) -> tuple[Daemon, threading.Thread]:
    daemon = Daemon(load_config(environ={}, overrides={"database.url": db_url, "http.port": 0,
                                                      "workers.count": workers}))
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
    command = [str(Path(sys.executable).parent / "amrorch"), "serve", "--workers", "0", "--port", str(port),
               "--db", f"sqlite:///{directory / 'accept.db'}"]
    daemon = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              env=dict(os.environ, AMRORCH_LOG_LEVEL="warning"))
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


def main() -> None:
    configure_logging("warning", "console")
    with tempfile.TemporaryDirectory() as tmp:
        directory = Path(tmp)
        http = http_throughput(directory)
        direct = direct_throughput(directory)
        latencies = sorted(plan_latency(directory))
    p99 = latencies[min(len(latencies) - 1, round(0.99 * (len(latencies) - 1)))]
    print(f"service_goals_accepted_http: {http:.0f} goals/s (target >= 500; SQLite, {CLIENTS} clients)")
    print(f"service_goals_accepted_direct_peer: {direct:.0f} goals/s (accept_goal without HTTP)")
    print(f"service_http_overhead_ratio: {direct / http:.2f} x")
    print(f"service_post_to_first_plan_median: {statistics.median(latencies) * 1000:.0f} ms "
          f"({len(latencies)} missions, fast-forward, lab)")
    print(f"service_post_to_first_plan_p99: {p99 * 1000:.0f} ms")


if __name__ == "__main__":
    main()
