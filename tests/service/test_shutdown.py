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
from tests.service.conftest import GOAL, start_daemon, wait_for

AMRORCH = str(Path(sys.executable).parent / "amrorch")


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


@pytest.mark.slow
def test_sigterm_halts_the_running_mission_between_ticks_and_exits_0(tmp_path):
    db_url = f"sqlite:///{tmp_path / 'log.db'}"
    port = free_port()
    env = dict(os.environ, AMRORCH_FLEET_SIM_SPEED="10", AMRORCH_LOG_FORMAT="json")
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
    lifecycle = [e for e in system if type(e).__name__ in ("WorkerStarted", "WorkerStopped")]
    assert [type(e).__name__ for e in lifecycle] == ["WorkerStarted", "WorkerStopped"]
    assert lifecycle[1].reason == "shutdown" and lifecycle[1].worker_id == lifecycle[0].worker_id
    taken = [e for e in system if type(e).__name__ == "LeaseTaken"]
    assert [(e.lease, e.worker_id, e.epoch) for e in taken] == [("mission:term", lifecycle[0].worker_id, 1)]
    assert [r.stream_version for r in stream] == list(range(1, len(stream) + 1))
    assert not {"MissionCompleted", "MissionAborted"} & {r.event_type for r in stream}
    # The halt closes the stream: a MissionHalted naming the worker, then the halt's TreeTicked
    # (no tick of its own: its number is the last tick's, the quiet ticks since folded in),
    # every running node to IDLE, all at the sim time the next tick would have run.
    assert stream[-2].event_type == "MissionHalted" and stream[-2].event.worker_id == lifecycle[0].worker_id
    assert fold_mission("term", stream).state == "halted"
    assert fold_mission("term", [*stream, stream[-3]._replace(position=stream[-1].position + 1)]).state == "running"
    assert stream[-2].sim_time == stream[-1].sim_time
    ticks = [r.event for r in stream if r.event_type == "TreeTicked"]
    halt, before = ticks[-1], ticks[-2]
    assert stream[-1].event is halt and halt.tick == before.tick + halt.idle_ticks
    assert halt.transitions and all(t[2] == "IDLE" for t in halt.transitions)
    assert [t.tick for t in ticks[:-1]] == sorted({t.tick for t in ticks[:-1]})


def _up(client: httpx.Client) -> bool:
    try:
        return client.get("/healthz").status_code == 200
    except httpx.TransportError:
        return False


@pytest.mark.slow
def test_restart_starts_accepted_goals_and_resumes_missions_halted_mid_run(tmp_path):
    db_url = f"sqlite:///{tmp_path / 'log.db'}"
    # A mission that ran a while, then its worker stopped (paced, so it is mid-run).
    daemon, thread = start_daemon(db_url, **{"fleet.sim_speed": 20.0})
    client = httpx.Client(base_url=f"http://127.0.0.1:{daemon.port}", timeout=10)
    client.post("/goals", json=dict(GOAL, mission_id="cut"))
    wait_for(lambda: client.get("/missions/cut").json()["plans"] >= 1)
    daemon.shutdown()
    thread.join(30)
    # A goal accepted while no worker ran.
    daemon, thread = start_daemon(db_url, **{"workers.count": 0})
    # (box_1 on to workstation_2, from where `cut`, resumed first, leaves it.)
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
        # One history: the halt, then the resumed ticks, versions without a gap; and a replay
        # re-derives every decision of it, the halt included.
        assert [r.stream_version for r in stream] == list(range(1, len(stream) + 1))
        assert [r.event_type for r in stream].count("MissionHalted") == 1
        reports = verify(store)
    assert kinds == ["WorkerStarted", "WorkerStopped"] * 2
    assert [r.mission_id for r in reports] == ["cut", "later"] and all(r.identical for r in reports), [
        r.divergence.describe() for r in reports if r.divergence
    ]
