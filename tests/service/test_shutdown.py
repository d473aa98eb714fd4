"""SIGTERM of a real `amrorch serve` process, and what a restart does with the missions it left."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
from pathlib import Path

import httpx
import pytest

from orchestrator.replay import verify
from orchestrator.service.views import fold_mission
from orchestrator.store import open_store
from orchestrator.store.leases import LeaseTable
from tests.service.conftest import GOAL, start_daemon, wait_for

AMRORCH = str(Path(sys.executable).parent / "amrorch")


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


@pytest.mark.slow
def test_sigterm_stops_between_steps_gives_the_leases_back_and_exits_0(tmp_path):
    db_url = f"sqlite:///{tmp_path / 'log.db'}"
    port = free_port()
    env = dict(os.environ, AMRORCH_FLEET_PACE="10", AMRORCH_LOG_FORMAT="json")
    process = subprocess.Popen(
        [AMRORCH, "serve", "--db", db_url, "--port", str(port)], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    try:
        client = httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=10)
        wait_for(lambda: _up(client), timeout=60)
        mission_id = client.post("/goals", json=dict(GOAL, mission_id="term")).json()["mission_id"]
        wait_for(lambda: client.get(f"/missions/{mission_id}").json()["plans"] >= 1, timeout=60)
        process.send_signal(signal.SIGTERM)
        _, stderr = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 0, stderr.decode()[-2000:]
    with open_store(db_url) as store:
        system = [r.event for r in store.read_stream("system")]
        stream = store.read_stream("mission-term")
        leases = LeaseTable(store).leases()
    lifecycle = [e for e in system if type(e).__name__ in ("WorkerStarted", "WorkerStopped")]
    assert [type(e).__name__ for e in lifecycle] == ["WorkerStarted", "WorkerStopped"]
    assert lifecycle[1].reason == "shutdown" and lifecycle[1].worker_id == lifecycle[0].worker_id
    taken = sorted((e.lease, e.worker_id, e.epoch) for e in system if type(e).__name__ == "LeaseTaken")
    assert taken == [("mission:term", lifecycle[0].worker_id, 1), ("world", lifecycle[0].worker_id, 1)]
    assert all(lease.holder is None for lease in leases)  # given back: the next worker takes them at once
    assert [r.stream_version for r in stream] == list(range(1, len(stream) + 1))
    # Nothing is written for a stop: the mission stays running in the log, to be folded and carried on.
    assert not {"MissionCompleted", "MissionAborted", "MissionHalted"} & {r.event_type for r in stream}
    assert fold_mission("term", stream).state == "running"
    assert not any(type(e).__name__ == "WorkerHeartbeat" for e in system)


def _up(client: httpx.Client) -> bool:
    try:
        return client.get("/healthz").status_code == 200
    except httpx.TransportError:
        return False


@pytest.mark.slow
def test_restart_takes_up_the_world_and_the_missions_where_the_log_left_them(tmp_path):
    db_url = f"sqlite:///{tmp_path / 'log.db'}"
    # A mission that ran a while, then its daemon stopped (paced, so it is mid-run).
    daemon, thread = start_daemon(db_url, **{"fleet.pace": 20.0})
    client = httpx.Client(base_url=f"http://127.0.0.1:{daemon.port}", timeout=10)
    client.post("/goals", json=dict(GOAL, mission_id="cut"))
    wait_for(lambda: client.get("/missions/cut").json()["plans"] >= 1)
    daemon.shutdown()
    thread.join(30)
    with open_store(db_url) as store:
        stopped_at = max(r.sim_time or 0.0 for r in store.read_all())
    # A goal accepted while no worker ran.
    daemon, thread = start_daemon(db_url, **{"workers.count": 0})
    # (box_1 on to workstation_2, from where `cut`, taken up first, leaves it.)
    onward = [dict(GOAL["orders"][0], destination="workstation_2")]
    httpx.post(f"http://127.0.0.1:{daemon.port}/goals", json=dict(GOAL, mission_id="later", orders=onward))
    daemon.shutdown()
    thread.join(30)
    daemon, thread = start_daemon(db_url)
    try:
        client = httpx.Client(base_url=f"http://127.0.0.1:{daemon.port}", timeout=10)
        later = wait_for(lambda: (v := client.get("/missions/later").json())["state"] == "completed" and v)
        cut = client.get("/missions/cut").json()
    finally:
        daemon.shutdown()
        thread.join(30)
    assert later["delivered"] == ["o1"]
    assert cut["state"] == "completed" and cut["delivered"] == ["o1"]
    with open_store(db_url) as store:
        kinds = [
            r.event_type for r in store.read_stream("system") if r.event_type in ("WorkerStarted", "WorkerStopped")
        ]
        stream = store.read_stream("mission-cut")
        simulation = store.read_stream("simulation")
        worlds = [r for r in simulation if r.event_type == "WorldStarted"]
        # One history: versions without a gap, and a replay re-derives every decision of it.
        assert [r.stream_version for r in stream] == list(range(1, len(stream) + 1))
        reports = verify(store)
    assert kinds == ["WorkerStarted", "WorkerStopped"] * 2
    # One world: started once, then taken up from the snapshot the stopping owner left, its clock going on.
    halted = [r for r in simulation if r.event_type == "WorldSnapshot" and r.position < worlds[1].position][-1]
    assert [w.event.restored_from for w in worlds] == [None, halted.position]
    assert worlds[1].sim_time >= stopped_at
    assert [r.mission_id for r in reports] == ["cut", "later"] and all(r.identical for r in reports), [
        r.describe() for r in reports if not r.identical
    ]


def _children(pid: int) -> list[int]:
    try:
        return [int(p) for p in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except FileNotFoundError:
        return []


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except FileNotFoundError:
        return False
    return state != "Z"


@pytest.mark.slow
def test_child_workers_die_with_a_daemon_killed_with_sigkill(tmp_path):
    port = free_port()
    process = subprocess.Popen(
        [AMRORCH, "serve", "--db", f"sqlite:///{tmp_path / 'log.db'}", "--port", str(port), "--workers", "3"],
        env=dict(os.environ, AMRORCH_FLEET_PACE="10"),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        children = wait_for(lambda: len(kids := _children(process.pid)) == 2 and kids, timeout=60)
        assert all(_alive(pid) for pid in children)
        process.send_signal(signal.SIGKILL)
        process.wait(10)
        wait_for(lambda: not any(_alive(pid) for pid in children), timeout=30, interval=0.1)
    finally:
        if process.poll() is None:
            process.kill()
        for pid in _children(process.pid):
            os.kill(pid, signal.SIGKILL)
