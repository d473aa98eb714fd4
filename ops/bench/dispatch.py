"""Dispatch figures: the assignment model against a greedy baseline, re-assignment, and an order merged through the API.

- assign: 200 orders (a box from a pick face to a drop station, seeded) to the warehouse's
  20 robots in one batch, queue limit 10: wall time of the model (target < 1 s) and the
  estimated total travel against a greedy nearest-free-robot baseline on the same orders
  in the same run (target >= 15 % less);
- reassign: a robot holding 5 queued goals is taken out of service through the API of a
  real daemon; wall time until all 5 are TaskReassigned in the log (target < 300 ms);
- order: case 4.2's second order added to a running mission with POST /missions/{id}/orders;
  wall time until the mission's next TreeDispatched (median, p99 over `--runs`).
Usage: python ops/bench/dispatch.py [--orders 200] [--seed 1] [--runs 20] [--skip-api]
"""

from __future__ import annotations

import argparse
import random
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path

from orchestrator.dispatch.assign import DispatchPolicy, RobotCandidate
from orchestrator.dispatch.batch import greedy_chained, plan_batch
from orchestrator.dispatch.travel import TravelMap, task_route
from orchestrator.knowledge.scenario_world import world_for_scenario
from orchestrator.knowledge.world import WorldModel
from orchestrator.vocabulary import END_EVENT_TYPES


def assignment_figures(count: int, seed: int) -> None:
    world = WorldModel.from_turtle(world_for_scenario("warehouse").turtle)
    travel_map = TravelMap.of(world)
    rows = world.query("SELECT ?r WHERE { ?r a cora:Robot }")
    robots = sorted(str(r["r"]).rsplit("#", 1)[-1] for r in rows)
    rng = random.Random(seed)
    boxes = sorted(c for c, (kind, loc) in travel_map.components.items() if kind == "box" and loc)
    drops = sorted(n for n in travel_map.locations if n.startswith("drop") or n.startswith("workstation"))
    picked = rng.sample(boxes, count)
    orders = {
        f"order_{k:04d}": [{"component_type": "box", "component": box, "destination": rng.choice(drops)}]
        for k, box in enumerate(picked)
    }
    policy = DispatchPolicy(queue_limit=-(-count // len(robots)))
    starts = {r: world.coordinates(r) for r in robots}
    tasks = {t: task_route(travel_map, o) for t, o in orders.items()}
    candidates = [RobotCandidate(r, True, 1.0) for r in robots]
    began = time.perf_counter()
    best = plan_batch(tasks, starts, candidates, policy)
    solved = time.perf_counter() - began
    greedy = greedy_chained(tasks, starts, candidates, policy)
    again = plan_batch(tasks, starts, candidates, policy)
    ours, theirs = best.travel, greedy.travel
    print(f"assign.orders: {count} orders, {len(robots)} robots, queue limit {policy.queue_limit}, seed {seed}")
    print(
        f"assign.unassigned: {sum(a.robot is None for a in best.assignments)} "
        f"(greedy {sum(a.robot is None for a in greedy.assignments)})"
    )
    print(f"assign.wall_time: {solved * 1000:.1f} ms (OR-Tools routing, {policy.search_solutions} solutions)")
    print(f"assign.total_travel: {ours:.1f} m (OR-Tools) vs {theirs:.1f} m (greedy nearest free robot)")
    print(f"assign.travel_saved: {100 * (theirs - ours) / theirs:.1f} %")
    print(f"assign.deterministic: {again.routes == best.routes}")


def _daemon(db_url: str, scenario: str, pace: float):
    """A real daemon (HTTP API, world, worker) on a free loopback port, and its client."""
    import httpx

    from orchestrator.log import configure_logging
    from orchestrator.service.config import load_config
    from orchestrator.service.server import Daemon

    configure_logging("warning")
    settings = load_config(
        environ={},
        overrides={"database.url": db_url, "http.port": 0, "fleet.pace": pace, "fleet.source": f"sim:{scenario}"},
    )
    daemon = Daemon(settings)
    thread = threading.Thread(target=daemon.serve, daemon=True)
    thread.start()
    while not daemon.server.started:
        time.sleep(0.02)
    return daemon, thread, httpx.Client(base_url=f"http://127.0.0.1:{daemon.port}", timeout=60)


def _wait(predicate, timeout: float = 120.0, every: float = 0.002):
    deadline = time.perf_counter() + timeout
    while time.perf_counter() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(every)
    raise SystemExit("timed out waiting")


def _types(store, mission_id: str) -> list:
    return store.read_stream(f"mission-{mission_id}", decode=False)


def _has(store, mission_id: str, *types: str, after: int = 0) -> bool:
    return any(r.event_type in types and r.position > after for r in _types(store, mission_id))


def reassign_figure(runs: int) -> None:
    from orchestrator.store import open_store

    box = {"order_id": "o1", "component_type": "box", "destination": "drop_s1"}
    times = []
    for run in range(runs):
        with tempfile.TemporaryDirectory() as tmp:
            db_url = f"sqlite:///{Path(tmp) / 'log.db'}"
            daemon, thread, client = _daemon(db_url, "warehouse", 1.0)
            store = open_store(db_url)
            try:
                robots = [r["robot"] for r in client.get("/robots").json()] or [f"amr_{k:02d}" for k in range(1, 21)]
                for r in robots[1:]:
                    client.post(f"/robots/{r}/service", json={"in_service": False})
                ids = []
                for k in range(6):
                    body = client.post("/goals", json={"mission_id": f"r{run}-{k}", "orders": [box]}).json()
                    assert body["robot"] == robots[0], body
                    ids.append(body["mission_id"])
                _wait(lambda s=store, m=ids[0]: any(r.event_type == "TreeTicked" for r in _types(s, m)))
                for r in robots[1:4]:
                    client.post(f"/robots/{r}/service", json={"in_service": True})
                began = time.perf_counter()
                client.post(f"/robots/{robots[0]}/service", json={"in_service": False})
                _wait(lambda s=store, q=ids[1:]: all(_has(s, m, "TaskReassigned") for m in q))
                times.append(time.perf_counter() - began)
            finally:
                store.close()
                client.close()
                daemon.shutdown()
                thread.join(30)
    print(
        f"reassign.five_queued: median {statistics.median(times) * 1000:.0f} ms, "
        f"max {max(times) * 1000:.0f} ms over {runs} runs (POST out of service -> 5 TaskReassigned in the log)"
    )


def order_figure(runs: int) -> None:
    from orchestrator.store import open_store

    goal = {"robot": "idmind", "orders": [{"order_id": "order_1", "component_type": "box", "component": "box_1",
                                            "destination": "workstation_1"}]}  # fmt: skip
    cylinder = {"order_id": "order_2", "component_type": "cylinder", "destination": "workstation_2",
                "priority": "HighPriority", "time_constraint": "TightSchedule"}  # fmt: skip
    times = []
    with tempfile.TemporaryDirectory() as tmp:
        db_url = f"sqlite:///{Path(tmp) / 'log.db'}"
        daemon, thread, client = _daemon(db_url, "lab", 1.0)
        store = open_store(db_url)
        try:
            for run in range(runs):
                mission_id = client.post("/goals", json=dict(goal, mission_id=f"o{run}")).json()["mission_id"]
                _wait(lambda m=mission_id: _has(store, m, "TreeDispatched"))
                began = time.perf_counter()
                added = client.post(f"/missions/{mission_id}/orders", json=cylinder).json()["position"]
                _wait(lambda m=mission_id, a=added: _has(store, m, "TreeDispatched", after=a))
                times.append(time.perf_counter() - began)
                client.post(f"/missions/{mission_id}/cancel", json={})
                _wait(lambda m=mission_id: _has(store, m, *END_EVENT_TYPES), timeout=600)
        finally:
            store.close()
            client.close()
            daemon.shutdown()
            thread.join(30)
    times.sort()
    p99 = times[min(len(times) - 1, round(0.99 * (len(times) - 1)))]
    print(
        f"order.to_new_tree: median {statistics.median(times) * 1000:.0f} ms, p99 {p99 * 1000:.0f} ms over {runs} "
        "runs (POST /missions/{id}/orders -> the merged plan's TreeDispatched; lab, pace 1.0)"
    )


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--orders", type=int, default=200)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--runs", type=int, default=20)
    parser.add_argument("--skip-api", action="store_true")
    args = parser.parse_args(argv)
    for seed in range(args.seed, args.seed + 3):
        assignment_figures(args.orders, seed)
    if not args.skip_api:
        reassign_figure(3)
        order_figure(args.runs)


if __name__ == "__main__":
    main(sys.argv[1:])
