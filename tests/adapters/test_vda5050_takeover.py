"""kill -9 of the daemon mid-mission: a new one carries on with the robots where they are, under the same orderId."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from orchestrator.events import (
    ActionAccepted,
    ActionEnded,
    MissionCompleted,
    VdaMessageSent,
    WorldStarted,
)
from orchestrator.replay.verify import verify
from orchestrator.service.config import PolicyConfig
from orchestrator.service.goals import GoalIn, accept_goal
from orchestrator.store import open_store

pytestmark = pytest.mark.slow  # a broker, simulated vehicles and daemons in processes of their own

PACE = 10.0
AMRORCH = str(Path(sys.executable).with_name("amrorch"))


def _start(*args: str, log: Path) -> subprocess.Popen:
    return subprocess.Popen([AMRORCH, *args], stdout=log.open("ab"), stderr=subprocess.STDOUT, start_new_session=True)


def _kill(process: subprocess.Popen) -> None:
    if process.poll() is None:
        os.killpg(process.pid, signal.SIGKILL)
    process.wait()


def _until(store, predicate, timeout: float, what: str):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        records = store.read_all(1)
        found = predicate(records)
        if found:
            return found
        time.sleep(0.05)
    raise AssertionError(f"{what}: not within {timeout} s")


def test_a_daemon_killed_mid_order_is_taken_over_without_resending(broker, tmp_path, any_url):
    db = any_url
    config = tmp_path / "amrorch.toml"
    config.write_text(
        f'[database]\nurl = "{db}"\n'
        f'[fleet]\nsource = "vda5050:{broker}"\nmap = "lab"\nrobots = "idmind=amrorch/idmind"\npace = {PACE}\n'
        "[workers]\nlease_ttl = 1.0\nheartbeat = 0.2\n"
        '[log]\nformat = "console"\nlevel = "warning"\n'
    )
    log = tmp_path / "processes.log"
    agv = _start(
        "sim", "agv", "--scenario", "lab", "--broker", broker, "--pace", str(PACE), "--state-every", "0.2", log=log
    )
    first = _start("worker", "--config", str(config), "--id", "w1", log=log)
    store = open_store(db)
    second = None
    try:
        _until(store, lambda rs: any(isinstance(r.event, WorldStarted) for r in rs), 60, "the first daemon's world")
        goal = GoalIn.model_validate(
            {"mission_id": "m1", "robot": "idmind",
             "orders": [{"order_id": "o1", "component_type": "box", "component": "box_1", "destination": "workstation_1"}]}
        )  # fmt: skip
        accept_goal(store, goal, PolicyConfig().event())

        def driving(records):
            moves = {r.event.action_id for r in records if isinstance(r.event, VdaMessageSent) and r.event.topic == "order"
                     and any(n for n in r.event.message["edges"])}  # fmt: skip
            accepted = {r.event.action_id for r in records if isinstance(r.event, ActionAccepted)}
            ended = {r.event.action_id for r in records if isinstance(r.event, ActionEnded)}
            return sorted((moves & accepted) - ended)

        in_progress = _until(store, driving, 90, "a drive in progress")
        killed_at = store.last_position()
        os.killpg(first.pid, signal.SIGKILL)
        first.wait()
        killed = time.monotonic()
        second = _start("worker", "--config", str(config), "--id", "w2", log=log)
        takeover = _until(
            store,
            lambda rs: [r for r in rs if r.position > killed_at and isinstance(r.event, WorldStarted)],
            60,
            "the second daemon's takeover",
        )[0]
        assert takeover.event.restored_from is not None
        _until(store, lambda rs: any(isinstance(r.event, MissionCompleted) for r in rs), 120, "the mission's end")
        took = time.monotonic() - killed
    finally:
        for p in (agv, first, second):
            if p is not None:
                _kill(p)
    records = store.read_all(1)
    sent = [r for r in records if isinstance(r.event, VdaMessageSent) and r.event.topic == "order"]
    # No command is sent twice, and the order in progress went on under its orderId.
    assert len({r.event.action_id for r in sent}) == len(sent), [r.event.action_id for r in sent]
    before = [r.event.message for r in sent if r.position <= killed_at]
    after = [r.event.message for r in sent if r.position > takeover.position]
    assert after and after[0]["orderId"] == before[-1]["orderId"], (before[-1]["orderId"], after[0]["orderId"])
    assert after[0]["orderUpdateId"] == before[-1]["orderUpdateId"] + 1
    ended = [r.event.action_id for r in records if isinstance(r.event, ActionEnded)]
    accepted = [r.event.action_id for r in records if isinstance(r.event, ActionAccepted)]
    assert len(ended) == len(set(ended)) and len(accepted) == len(set(accepted)) and in_progress[0] in ended
    completed = next(r.event for r in records if isinstance(r.event, MissionCompleted))
    assert completed.delivered == ("o1",)
    reports = verify(store, "m1")
    assert all(r.identical for r in reports), [r.describe() for r in reports]
    store.close()
    print(f"killed -> mission done: {took:.1f} s")
