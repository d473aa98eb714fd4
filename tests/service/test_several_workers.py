"""Three `amrorch worker` processes on one PostgreSQL log; one is killed -9 mid-mission.

Thirty missions of a three-robot fleet, so the workers drive missions at once. Every mission completes; every stream's versions run 1..n; each mission's events were
written by one lease holder at a time (epochs never interleave); the killed worker's
mission was taken over at the next epoch and resumed, and replaying the whole log
re-derives every decision, so no decision was taken twice.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from orchestrator.events import PolicyConfigured
from orchestrator.mission.lab_fleet import fleet_names, load_fleet_world, write_fleet_scenario
from orchestrator.replay import verify
from orchestrator.service.goals import GoalIn, accept_goal
from orchestrator.store import open_store
from orchestrator.store.leases import LeaseTable
from tests.service.conftest import wait_for

AMRORCH = str(Path(sys.executable).parent / "amrorch")
MISSIONS = 30
WORKERS = 3


ROBOTS = fleet_names(3)


def shuttle(i: int) -> GoalIn:
    """box_1 back and forth between two workstations: each goal needs the one before it done."""
    destination = "workstation_2" if i % 2 == 0 else "workstation_1"
    return GoalIn.model_validate(
        {
            "robot": "idmind",
            "mission_id": f"m{i:02d}",
            "orders": [{"order_id": "o1", "component_type": "box", "component": "box_1", "destination": destination}],
        }
    )


def fleet_shuttle(i: int) -> GoalIn:
    """Mission i of the three-robot fleet: robot i % 3 moves its own box to the other workstation."""
    k = i % len(ROBOTS)
    trip = i // len(ROBOTS)
    return GoalIn.model_validate(
        {
            "robot": ROBOTS[k],
            "mission_id": f"m{i:02d}",
            "orders": [
                {
                    "order_id": "o1",
                    "component_type": "box",
                    "component": f"box_ws2_{k + 1:02d}",
                    "destination": ("workstation_1", "workstation_2")[trip % 2],
                }
            ],
        }
    )


def start_worker(db_url: str, name: str, log_dir: Path, scenario: Path) -> subprocess.Popen:
    env = dict(
        os.environ,
        AMRORCH_WORKERS_LEASE_TTL="2",
        AMRORCH_WORKERS_HEARTBEAT="0.5",
        AMRORCH_FLEET_SOURCE=f"sim:{scenario}",
        AMRORCH_WORKERS_CAPACITY="1",  # one mission a worker
        AMRORCH_LOG_FORMAT="json",
        AMRORCH_LOG_LEVEL="info",
    )
    with open(log_dir / f"{name}.log", "wb") as out:
        return subprocess.Popen(
            [AMRORCH, "worker", "--db", db_url, "--id", name], env=env, stdout=subprocess.DEVNULL, stderr=out
        )


def running_mission(store) -> tuple[str, str] | None:
    """(mission, holder) of a mission that has planned and not ended, held by a live lease."""
    for lease in LeaseTable(store).leases("mission:"):
        if lease.holder is None:
            continue
        stream = store.read_stream(f"mission-{lease.name.removeprefix('mission:')}", decode=False)
        kinds = {r.event_type for r in stream}
        if "ActionStarted" in kinds and not kinds & {"MissionCompleted", "MissionAborted"}:
            return lease.name.removeprefix("mission:"), lease.holder
    return None


@pytest.mark.slow
def test_three_workers_thirty_missions_one_killed_mid_run(pg_url, tmp_path):
    store = open_store(pg_url)
    load_fleet_world(store, ROBOTS)
    scenario = write_fleet_scenario(tmp_path, ROBOTS)
    for i in range(MISSIONS):
        accept_goal(store, fleet_shuttle(i), PolicyConfigured())
    workers = {f"w{i}": start_worker(pg_url, f"w{i}", tmp_path, scenario) for i in range(1, WORKERS + 1)}
    try:
        # Let a few missions pass, then kill whoever drives the current one mid-run.
        wait_for(lambda: len(store.stream_ids("mission-")) and _completed(store) >= 3, timeout=120)
        victim_mission, victim = wait_for(lambda: running_mission(store), timeout=60, interval=0.01)
        workers[victim].send_signal(signal.SIGKILL)
        workers[victim].wait(10)
        wait_for(lambda: _completed(store) == MISSIONS, timeout=300, interval=0.2)
    finally:
        for _name, process in workers.items():
            if process.poll() is None:
                process.send_signal(signal.SIGTERM)
        codes = {name: process.wait(60) for name, process in workers.items()}
    logs = "\n".join((tmp_path / f"{n}.log").read_text()[-3000:] for n in workers)
    assert codes[victim] == -signal.SIGKILL
    assert all(code == 0 for name, code in codes.items() if name != victim), (codes, logs)

    records = store.read_all()
    by_stream: dict[str, list] = {}
    for r in records:
        by_stream.setdefault(r.stream_id, []).append(r)
    for stream_id, items in by_stream.items():
        assert [r.stream_version for r in items] == list(range(1, len(items) + 1)), stream_id
    outcomes = {
        s: [r.event_type for r in items if r.event_type in ("MissionCompleted", "MissionAborted")]
        for s, items in by_stream.items()
        if s.startswith("mission-")
    }
    assert outcomes == {f"mission-m{i:02d}": ["MissionCompleted"] for i in range(MISSIONS)}, logs

    # The workers shared the fleet: every one drove missions, and missions ran at the same time.
    taken = [r.event for r in by_stream["system"] if r.event_type == "LeaseTaken"]
    assert {e.worker_id for e in taken} == set(workers)
    spans = {}
    for r in records:
        if (
            r.correlation_id in {f"m{i:02d}" for i in range(MISSIONS)} and r.event_type == "SimulationStarted"
        ) or r.event_type in ("MissionCompleted",):
            start, _ = spans.get(r.correlation_id, (r.position, r.position))
            spans[r.correlation_id] = (start, r.position)
    assert any(a[0] < b[1] and b[0] < a[1] for m, a in spans.items() for n, b in spans.items() if m < n)

    # One holder at a time: along each mission's events the lease epoch never goes back.
    holder_of = {(e.lease, e.epoch): e.worker_id for e in taken}
    for i in range(MISSIONS):
        mission_id = f"m{i:02d}"
        epochs = [
            r.metadata.get("epoch")
            for r in records
            if r.correlation_id == mission_id and r.event_type not in ("PolicyConfigured", "GoalAccepted")
        ]
        assert None not in epochs and epochs == sorted(epochs), (mission_id, epochs)
    victim_epochs = sorted(e.epoch for e in taken if e.lease == f"mission:{victim_mission}")
    assert victim_epochs[:2] == [1, 2], victim_epochs
    assert holder_of[(f"mission:{victim_mission}", 1)] == victim
    assert holder_of[(f"mission:{victim_mission}", 2)] != victim
    stream = by_stream[f"mission-{victim_mission}"]
    assert {r.metadata.get("epoch") for r in stream[3:]} >= {1, 2}, "the mission was resumed, not restarted"
    assert [r.event_type for r in stream].count("SimulationStarted") == 1

    # The whole log replays: every decision re-derived once, in order.
    reports = verify(store, records=records)
    assert len(reports) == MISSIONS and all(r.identical for r in reports), [
        r.divergence.describe() for r in reports if r.divergence
    ]
    beats = [r.event for r in by_stream["system"] if r.event_type == "WorkerHeartbeat"]
    assert {b.worker_id for b in beats} == set(workers)
    store.close()


def _completed(store) -> int:
    return sum(1 for r in store.read_all(decode=False) if r.event_type == "MissionCompleted")


def test_a_worker_whose_lease_was_taken_over_writes_nothing_more_for_that_mission(any_url):
    """w1 stalls past its lease (no heartbeat); w2 takes the mission over and resumes it; w1's next
    tick is refused by the store, and w1 drops the mission without writing anything."""
    import threading

    from orchestrator.mission.simulation import SimulatedFleet
    from orchestrator.service.worker import LeasedClaims, MissionWorker

    store = open_store(any_url)
    accept_goal(store, shuttle(0), PolicyConfigured())
    fleet = SimulatedFleet("lab", seed=1)
    stop = threading.Event()
    w1 = MissionWorker(store, fleet, worker_id="w1", claims=LeasedClaims(store, ttl=0.3))
    w1.discover()
    for _ in range(300):
        w1.tick_round(stop)
    assert "m00" in w1.running
    time.sleep(0.4)  # w1 stalls: its lease expires unrenewed
    w2 = MissionWorker(store, fleet, worker_id="w2", claims=LeasedClaims(store, ttl=60))
    w2.discover()
    assert "m00" in w2.running and w2.stats.missions_resumed == 1
    before = store.last_position()
    for _ in range(1000):  # quiet ticks write nothing; the first tick with something to write is refused
        w1.tick_round(stop)
        if "m00" not in w1.running:
            break
    assert "m00" not in w1.running and w1.stats.leases_lost == 1
    assert store.last_position() == before, "the stale worker appended nothing"
    while w2.running:
        w2.tick_round(stop)
    stream = store.read_stream("mission-m00")
    assert [r.event_type for r in stream].count("MissionCompleted") == 1
    epochs = [r.metadata.get("epoch") for r in stream[3:]]
    assert epochs == sorted(epochs) and set(epochs) == {1, 2}
    assert [r.stream_version for r in stream] == list(range(1, len(stream) + 1))
    (report,) = verify(store, "m00")
    assert report.identical, report.divergence and report.divergence.describe()
    store.close()


@pytest.mark.slow
def test_serve_with_workers_3_runs_two_child_workers_restarts_a_dead_one_and_stops_them(pg_url, tmp_path):
    import httpx

    from tests.service.test_shutdown import free_port

    port = free_port()
    env = dict(
        os.environ,
        AMRORCH_WORKERS_LEASE_TTL="2",
        AMRORCH_WORKERS_HEARTBEAT="0.5",
        AMRORCH_SPARQL_PROJECTION=str(tmp_path / "projection"),
    )
    daemon = subprocess.Popen(
        [AMRORCH, "serve", "--db", pg_url, "--port", str(port), "--workers", "3"],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    store = open_store(pg_url)

    def started() -> list:
        return [r.event for r in store.read_stream("system") if r.event_type == "WorkerStarted"]

    try:
        wait_for(lambda: len(started()) == 3, timeout=60)
        children = [e for e in started() if e.pid != daemon.pid]
        assert len(children) == 2
        os.kill(children[0].pid, signal.SIGKILL)
        wait_for(lambda: len(started()) == 4, timeout=30)  # the daemon started another
        client = httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=10)
        for i in range(4):
            client.post("/goals", json=shuttle(i).model_dump(exclude_none=True)).raise_for_status()
        wait_for(lambda: _completed(store) == 4, timeout=120)
        daemon.send_signal(signal.SIGTERM)
        _, stderr = daemon.communicate(timeout=60)
    finally:
        if daemon.poll() is None:
            daemon.kill()
    assert daemon.returncode == 0, stderr.decode()[-2000:]
    system = [r.event for r in store.read_stream("system")]
    stopped = {e.worker_id for e in system if type(e).__name__ == "WorkerStopped"}
    alive = {e.worker_id for e in system if type(e).__name__ == "WorkerStarted" and e.pid != children[0].pid}
    assert len(alive) == 3 and alive <= stopped, "every worker that was not killed recorded its stop"
    store.close()
