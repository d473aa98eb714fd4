"""Three `amrorch worker` processes on one PostgreSQL log, one world: the world's owner and another
worker are killed -9 mid-shift, and two replacements are started as a supervisor would.

Ten robots of the lab fleet share one simulation; forty orders keep them busy at the
same time. Afterwards every order ended delivered (or aborted with its reason);
every stream's versions run 1..n; no action was started or reported twice; along
each mission's events the lease epoch never goes back; the world was taken up by
another worker where the log left it; and replaying the whole log re-derives every
decision, so no decision was taken twice.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterable
from pathlib import Path

import pytest

from orchestrator.events import PolicyConfigured, RobotServiceChanged
from orchestrator.replay import verify
from orchestrator.runtime.lab_fleet import fleet_names, load_fleet_world, write_fleet_scenario
from orchestrator.service.goals import GoalIn, accept_goal
from orchestrator.service.mission_commands import change_service, open_reboot_requests
from orchestrator.store import open_store
from orchestrator.store.leases import LeaseTable
from tests.service.conftest import mission_story, wait_for

AMRORCH = str(Path(sys.executable).parent / "amrorch")
MISSIONS = 40
WORKERS = 3


ROBOTS = fleet_names(10)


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


def fleet_order(i: int) -> GoalIn:
    """Mission i of the fleet: robot i % 10 brings a box (any: the planner and recovery choose which, and
    another mission's are held for it) to workstation_1 or workstation_2, in turn."""
    k = i % len(ROBOTS)
    trip = i // len(ROBOTS)
    return GoalIn.model_validate(
        {
            "robot": ROBOTS[k],
            "mission_id": f"m{i:02d}",
            "orders": [
                {"order_id": "o1", "component_type": "box", "destination": ("workstation_1", "workstation_2")[trip % 2]}
            ],
        }
    )


def start_worker(db_url: str, name: str, log_dir: Path, scenario: Path) -> subprocess.Popen:
    env = dict(
        os.environ,
        AMRORCH_WORKERS_LEASE_TTL="2",
        AMRORCH_WORKERS_HEARTBEAT="0.5",
        AMRORCH_FLEET_SOURCE=f"sim:{scenario}",
        AMRORCH_FLEET_PACE="10",
        AMRORCH_WORKERS_CAPACITY="4",  # so the missions spread over the workers
        AMRORCH_LOG_FORMAT="json",
        AMRORCH_LOG_LEVEL="info",
    )
    with open(log_dir / f"{name}.log", "wb") as out:
        return subprocess.Popen(
            [AMRORCH, "worker", "--db", db_url, "--id", name], env=env, stdout=subprocess.DEVNULL, stderr=out
        )


def running_mission(store, dead: Iterable[str] = ()) -> tuple[str, str] | None:
    """(mission, holder) of a mission that has planned and not ended, held by a worker not in `dead` (a dead
    worker's leases keep its name until a live worker has room to take them over)."""
    for lease in LeaseTable(store).leases("mission:"):
        if lease.holder is None or lease.holder in dead:
            continue
        stream = store.read_stream(f"mission-{lease.name.removeprefix('mission:')}", decode=False)
        kinds = {r.event_type for r in stream}
        if "ActionStarted" in kinds and not kinds & {"MissionCompleted", "MissionAborted"}:
            return lease.name.removeprefix("mission:"), lease.holder
    return None


def _return_to_service(store) -> bool:
    """Answer every open reboot request by returning its robot to service; False (keep waiting)."""
    records = store.read_all(decode=False)
    answered = {r.payload.get("request_id") for r in records if r.event_type == "OperatorResponded"}
    answered |= {a for r in records if r.event_type == "RobotServiceChanged" for a in r.payload.get("answers", ())}
    for robot in ROBOTS:
        answers = open_reboot_requests(records, robot, answered)
        if answers:
            change_service(store, RobotServiceChanged(robot, True, "floor", "rebooted", answers), f"{answers[-1]}")
    return False


def world_owner(store) -> str | None:
    held = [lease.holder for lease in LeaseTable(store).leases("world") if lease.name == "world"]
    return held[0] if held else None


@pytest.mark.slow
def test_three_workers_ten_robots_forty_orders_world_owner_and_a_worker_killed(pg_url, tmp_path):
    store = open_store(pg_url)
    load_fleet_world(store, ROBOTS)
    scenario = write_fleet_scenario(tmp_path, ROBOTS)
    for i in range(MISSIONS):
        accept_goal(store, fleet_order(i), PolicyConfigured())
    workers = {f"w{i}": start_worker(pg_url, f"w{i}", tmp_path, scenario) for i in range(1, WORKERS + 1)}
    killed: list[str] = []
    try:
        # Mid-shift: kill the world's owner; then, once a new owner runs the world, a worker driving missions.
        wait_for(lambda: _ended(store) >= 5, timeout=300)
        owner = wait_for(lambda: world_owner(store), timeout=60)
        workers[owner].send_signal(signal.SIGKILL)
        workers[owner].wait(10)
        killed.append(owner)
        wait_for(lambda: (o := world_owner(store)) not in (None, owner) and o, timeout=60)
        victim_mission, victim = wait_for(lambda: running_mission(store, killed), timeout=120, interval=0.05)
        workers[victim].send_signal(signal.SIGKILL)
        workers[victim].wait(10)
        killed.append(victim)
        # The supervisor (systemd's Restart=, `serve --workers`) starts replacements: with one worker left at
        # its capacity the robots of missions nobody may drive would stand where they stopped, in the way.
        for name in ("w4", "w5"):
            workers[name] = start_worker(pg_url, name, tmp_path, scenario)
        # An aborted mission takes its robot out of service; the floor's operator returns it (the answer to
        # its reboot request), as POST /robots/{id}/service does, so the robot's next orders run.
        wait_for(lambda: _return_to_service(store) or _ended(store) == MISSIONS, timeout=900, interval=0.5)
    finally:
        for _name, process in workers.items():
            if process.poll() is None:
                process.send_signal(signal.SIGTERM)
        codes = {name: process.wait(60) for name, process in workers.items()}
    logs = "\n".join((tmp_path / f"{n}.log").read_text()[-3000:] for n in workers)
    assert all(codes[k] == -signal.SIGKILL for k in killed)
    assert all(code == 0 for name, code in codes.items() if name not in killed), (codes, logs)

    records = store.read_all()
    by_stream: dict[str, list] = {}
    for r in records:
        by_stream.setdefault(r.stream_id, []).append(r)
    for stream_id, items in by_stream.items():
        assert [r.stream_version for r in items] == list(range(1, len(items) + 1)), stream_id
    outcomes = {
        s: [r for r in items if r.event_type in ("MissionCompleted", "MissionAborted")]
        for s, items in by_stream.items()
        if s.startswith("mission-")
    }
    assert sorted(outcomes) == sorted(f"mission-m{i:02d}" for i in range(MISSIONS))
    assert all(len(ends) == 1 for ends in outcomes.values()), "a mission ended twice"
    aborted = {s: e[0].event.reason for s, e in outcomes.items() if e[0].event_type == "MissionAborted"}
    assert all(reason for reason in aborted.values())
    # Ten robots crowd the lab: a robot blocked by another asks for help, and a mission that waits out two
    # unanswered requests (600 s each) meets its sim time limit. Nothing else may abort one: not the kills.
    stories = "\n".join(mission_story(by_stream[s], records) for s in sorted(aborted))
    assert set(aborted.values()) <= {"sim time limit 1800 s reached", "contextual and global recoveries exhausted"}, (
        aborted,
        stories,
        logs,
    )
    assert len(aborted) <= MISSIONS // 4, (aborted, logs)

    # No event twice: each action started once, reported accepted and ended at most once.
    for kind in ("ActionStarted", "ActionAccepted", "ActionEnded"):
        ids = [r.event.action_id for r in records if r.event_type == kind and r.event.action_id]
        assert len(ids) == len(set(ids)), kind
    for stream, items in by_stream.items():
        ticks = [r.event.tick for r in items if r.event_type == "TreeTicked"]
        assert ticks == sorted(set(ticks)), stream

    # The world: started once, taken up by another worker after its owner died; every worker drove missions.
    taken = [r.event for r in by_stream["system"] if r.event_type == "LeaseTaken"]
    world_epochs = [(e.epoch, e.worker_id) for e in taken if e.lease == "world"]
    assert world_epochs[0] == (1, killed[0]) and any(w != killed[0] for _, w in world_epochs[1:])
    worlds = [r.event for r in by_stream["simulation"] if r.event_type == "WorldStarted"]
    assert worlds[0].restored_from is None and all(w.restored_from is not None for w in worlds[1:])
    drove = {e.worker_id for e in taken if e.lease.startswith("mission:")}
    assert {f"w{i}" for i in range(1, WORKERS + 1)} <= drove and drove & {"w4", "w5"}

    # One holder at a time: along each mission's events (and the world's) the lease epoch never goes back.
    for i in range(MISSIONS):
        mission_id = f"m{i:02d}"
        epochs = [
            r.metadata.get("epoch")
            for r in records
            if r.correlation_id == mission_id
            and r.event_type not in ("PolicyConfigured", "GoalAccepted")
            and not r.stream_id.startswith("robot-")
        ]
        assert None not in epochs and epochs == sorted(epochs), (mission_id, epochs)
    world_written = [r.metadata.get("epoch") for r in records if r.stream_id.startswith("robot-")]
    assert world_written == sorted(world_written)
    victim_epochs = sorted(e.epoch for e in taken if e.lease == f"mission:{victim_mission}")
    assert len(victim_epochs) >= 2 and victim_epochs == sorted(set(victim_epochs))

    # The whole log replays: every decision re-derived once, in order.
    reports = verify(store, records=records)
    assert len(reports) == MISSIONS and all(r.identical for r in reports), [
        r.describe() for r in reports if not r.identical
    ]
    assert not any(r.event_type == "WorkerHeartbeat" for r in by_stream["system"])
    store.close()


def _ended(store) -> int:
    return sum(1 for r in store.read_all(decode=False) if r.event_type in ("MissionCompleted", "MissionAborted"))


def test_a_worker_whose_lease_was_taken_over_writes_nothing_more_for_that_mission(any_url):
    """w1 stalls past its mission's lease (no heartbeat); w2 takes the mission over and folds it from
    the log; w1's next write is refused by the store, and w1 drops the mission without writing anything."""
    import threading

    from orchestrator.runtime.claims import LeasedClaims
    from orchestrator.runtime.worker import FleetSource, FleetWorker

    store = open_store(any_url)
    accept_goal(store, shuttle(0), PolicyConfigured())
    stop = threading.Event()
    w1 = FleetWorker(store, FleetSource("lab"), worker_id="w1", claims=LeasedClaims(store, ttl=0.5), pace=0.0)
    w1.heartbeat()
    while w1.stats.sim_time < 5.0:
        w1.step(stop)
    assert "m00" in w1.drivers
    time.sleep(0.6)  # w1 stalls: its leases (the world's, the mission's) expire unrenewed
    w2 = FleetWorker(store, FleetSource("lab"), worker_id="w2", claims=LeasedClaims(store, ttl=60), pace=0.0)
    w2.heartbeat()
    assert "m00" in w2.drivers and w2.stats.missions_resumed == 1 and w2.world is not None
    written = {r.position for r in store.read_all(decode=False)}
    for _ in range(5000):  # quiet ticks write nothing; the first step with something to write is refused
        w2.step(stop)
        w1.step(stop)
        if "m00" not in w1.drivers and w1.world is None:
            break
    assert "m00" not in w1.drivers and w1.world is None and w1.stats.leases_lost == 2
    new = [r for r in store.read_all(decode=False) if r.position not in written]
    assert all(r.metadata.get("epoch") == 2 for r in new if r.stream_id != "system"), (
        "the stale worker appended nothing"
    )
    while "m00" in w2.drivers:
        w2.step(stop)
    stream = store.read_stream("mission-m00")
    assert [r.event_type for r in stream].count("MissionCompleted") == 1
    epochs = [r.metadata.get("epoch") for r in stream[2:]]
    assert epochs == sorted(epochs) and set(epochs) == {1, 2}
    assert [r.stream_version for r in stream] == list(range(1, len(stream) + 1))
    (report,) = verify(store, "m00")
    assert report.identical, report.describe()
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
        AMRORCH_FLEET_PACE="20",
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
        wait_for(lambda: _ended(store) == 4, timeout=300)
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
