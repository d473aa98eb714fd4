"""A real daemon on a loopback port (uvicorn in a thread), over a fresh SQLite log."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass

import httpx
import pytest

from orchestrator.log import configure_logging
from orchestrator.service.config import load_config
from orchestrator.service.server import Daemon

GOAL = {
    "robot": "idmind",
    "orders": [{"order_id": "o1", "component_type": "box", "component": "box_1", "destination": "workstation_1"}],
}


@dataclass
class Running:
    daemon: Daemon
    client: httpx.Client
    url: str
    db_url: str


def start_daemon(db_url: str, **overrides) -> tuple[Daemon, threading.Thread]:
    """A daemon on a free port; at `--pace max` unless `fleet.pace` is given (tests do not wait for real time)."""
    settings = load_config(
        environ={}, overrides={"database.url": db_url, "http.port": 0, "fleet.pace": 0.0, **overrides}
    )
    daemon = Daemon(settings)
    thread = threading.Thread(target=daemon.serve, daemon=True)
    thread.start()
    deadline = time.monotonic() + 30
    while not daemon.server.started:
        if time.monotonic() > deadline or not thread.is_alive():
            raise RuntimeError("daemon did not start")
        time.sleep(0.02)
    return daemon, thread


@pytest.fixture(autouse=True)
def _logging_to_real_stderr():
    # CLI tests elsewhere leave structlog bound to a CliRunner's closed stream.
    configure_logging("warning")


@pytest.fixture
def running(tmp_path, request) -> Iterator[Running]:
    """A daemon; `@pytest.mark.parametrize("running", [{...overrides}], indirect=True)` to configure."""
    overrides = getattr(request, "param", {}) or {}
    db_url = f"sqlite:///{tmp_path / 'log.db'}"
    daemon, thread = start_daemon(db_url, **overrides)
    url = f"http://127.0.0.1:{daemon.port}"
    with httpx.Client(base_url=url, timeout=30) as client:
        yield Running(daemon, client, url, db_url)
    daemon.shutdown()
    thread.join(30)


def wait_for(predicate, timeout: float = 60.0, interval: float = 0.05):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(interval)
    raise AssertionError("condition not met in time")


_STORY = (
    "GoalAccepted",
    "PlanProduced",
    "PlanNotFound",
    "PlannerCrashed",
    "FailureDetected",
    "FailureDiagnosed",
    "RecoveryDecided",
    "HelpRequested",
    "MissionCompleted",
    "MissionAborted",
)


def mission_story(mission: list, records: list) -> str:
    """A mission's failures and what recovery made of them, with the world's events about its robot."""
    robot = next(r.payload["robot"] for r in mission if r.event_type == "GoalAccepted")
    first, last = mission[0].position, mission[-1].position
    own = {r.position for r in mission}
    lines = [
        f"  {r.sim_time} {r.stream_id} {r.event_type} {r.payload}"
        for r in records
        if first <= r.position <= last
        and (
            (r.position in own and r.event_type in _STORY)
            or (not r.stream_id.startswith("mission-") and robot in str(r.payload) and "Pose" not in r.event_type)
        )
    ]
    return "\n".join(lines)
