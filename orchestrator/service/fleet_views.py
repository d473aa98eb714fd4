"""What the API shows of the fleet: the world's sim time and owner, every robot's pose and state, live.

Poses come from the world's owner: this daemon's own world (`LiveFleet`, memory)
when it hosts it, else the `live_state` row the owner publishes a few times a
second. Whether a robot is in service and which mission it drives come from the
log's read model (`MissionBoard`). None of this is history: the log keeps the
coalesced pose reports; these views are for screens.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from typing import Any

from orchestrator.errors import OrchestratorError
from orchestrator.runtime.world_host import LiveFleet
from orchestrator.service.views import MissionBoard
from orchestrator.store import EventStore, RecordedEvent
from orchestrator.store.leases import LeaseTable
from orchestrator.store.live import LiveTable

#: Wall seconds between pose frames on the event stream (10 Hz).
POSE_PERIOD = 0.1


class FleetViews:
    """Answers GET /world, /robots and /robots/{id}, and feeds pose frames to the event stream."""

    def __init__(self, store: EventStore, live: LiveFleet | None, board: MissionBoard, scenario: str = "") -> None:
        self.store = store
        self.live = live
        self.board = board
        self.scenario = scenario
        self._table = _optional(LiveTable, store)
        self._leases = _optional(LeaseTable, store)

    def _published(self) -> tuple[float | None, float | None, dict[str, dict[str, Any]]]:
        """(sim time, pace, robots) from this process's world, else from the owner's published row."""
        live = self.live
        if live is not None and live.version:
            robots = {name: _view_json(v) for name, v in live.robots.items()}
            return live.sim_time, live.pace, robots
        if self._table is not None:
            value = self._table.get("world")
            if value is not None:
                return value.sim_time, value.payload.get("pace"), dict(value.payload.get("robots", {}))
        return None, None, {}

    def world(self) -> dict[str, Any]:
        sim_time, pace, robots = self._published()
        owner = None
        if self._leases is not None:
            held = [lease for lease in self._leases.leases("world") if lease.name == "world"]
            owner = held[0].holder if held else None
        return {
            "scenario": self.scenario,
            "sim_time": sim_time,
            "pace": "max" if pace == 0 else pace,
            "owner": owner,
            "robots": len(robots),
        }

    def robots(self) -> list[dict[str, Any]]:
        _, _, poses = self._published()
        names = sorted(set(poses) | set(self.board.robots()))
        return [self._robot(name, poses.get(name)) for name in names]

    def robot(self, name: str) -> dict[str, Any] | None:
        _, _, poses = self._published()
        if name not in poses and name not in self.board.robots():
            return None
        return self._robot(name, poses.get(name))

    def _robot(self, name: str, pose: dict[str, Any] | None) -> dict[str, Any]:
        status = self.board.robot_status.get(name, "CandidateForMission")
        return {
            "robot": name,
            "pose": None if pose is None else {k: pose.get(k) for k in ("x", "y", "theta")},
            "v": None if pose is None else pose.get("v"),
            "battery": None if pose is None else pose.get("battery"),
            "docked": None if pose is None else pose.get("docked"),
            "localised": None if pose is None else pose.get("localised"),
            "state": _state(pose),
            "action": None if pose is None else (pose.get("action") or None),
            "waiting_for": None if pose is None else pose.get("waiting_for"),
            "mission": self.board.current_mission(name),
            "status": status,
            "in_service": status != "NonCandidateForMission",
        }

    def pose_frame(self) -> dict[str, Any] | None:
        """The poses for an event-stream frame (None before any world has published)."""
        sim_time, _, robots = self._published()
        if sim_time is None:
            return None
        return {"sim_time": sim_time, "robots": robots}


def live_frames(
    store: EventStore,
    start: int,
    stop: threading.Event | Any,
    views: FleetViews | None,
    *,
    idle: float = POSE_PERIOD,
) -> Iterator[RecordedEvent | dict[str, Any]]:
    """The log from `start` as it grows, with a pose frame (a dict) every POSE_PERIOD while poses change."""
    position = start
    last_pose = 0.0
    last_sim: float | None = None
    while not stop.is_set():
        batch = store.read_all(position, 500, decode=False)
        if batch:
            yield from batch
            position = batch[-1].position + 1
        else:
            store.wait_for_events(position - 1, idle)
        now = time.monotonic()
        if views is not None and now - last_pose >= POSE_PERIOD:
            frame = views.pose_frame()
            if frame is not None and frame["sim_time"] != last_sim:
                last_pose, last_sim = now, frame["sim_time"]
                yield frame


def _view_json(v) -> dict[str, Any]:
    return {**v.as_json(), "path": v.path}


def _state(pose: dict[str, Any] | None) -> str:
    if pose is None:
        return "unknown"
    if pose.get("docked"):
        return "docked"
    if pose.get("action"):
        return "busy"
    return "idle"


def _optional(cls, store: EventStore):
    try:
        return cls(store)
    except OrchestratorError:
        return None


__all__ = ["POSE_PERIOD", "FleetViews", "live_frames"]
