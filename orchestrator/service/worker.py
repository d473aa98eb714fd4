"""The worker loop: claims unfinished missions from the log and drives them tick by tick.

One `MissionWorker` interleaves its missions one tick each (round-robin), one
mission a robot at a time (later goals for a busy robot wait in acceptance order), paced
to `sim_speed` × real time or in fast-forward, and stops between ticks: running
trees are halted and recorded, then `WorkerStopped` goes to `system`. Which
missions a worker may drive is asked of a `MissionClaims` object; the only one
here, `SoleWorkerClaims`, claims every mission (one worker, e.g. on SQLite). A
leasing implementation (PostgreSQL, issue 7 item 3) plugs in behind the same
three calls. It is not the HTTP layer (`app.py`).
"""

from __future__ import annotations

import os
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

from orchestrator.errors import OrchestratorError
from orchestrator.events import MissionAborted, PolicyConfigured, WorkerStarted, WorkerStopped
from orchestrator.log import get_logger
from orchestrator.mission.runner import MissionRunner
from orchestrator.mission.state import MissionOrder
from orchestrator.robot import SteppedAdapter
from orchestrator.store import ANY_VERSION, EventStore

SYSTEM_STREAM = "system"
#: Wall seconds between looks for new goals while missions run (a look is one log query).
DISCOVER_EVERY = 0.05
#: Why a mission that was mid-run when its worker stopped is aborted on restart.
INTERRUPTED = ("interrupted: its worker stopped mid-run, and the simulator's state "
               "cannot be rebuilt from the log, so the mission cannot continue")

log = get_logger("service.worker")


@dataclass(slots=True)
class _Known:
    """What the worker's scan of the log learned about one mission."""

    goal_version: int = 0
    goal_position: int = 0
    robot: str = ""
    version: int = 0
    finished: bool = False


class MissionClaims(Protocol):
    """Which unfinished missions a worker may drive (a lease table, in the multi-worker case)."""

    def claim(self, worker_id: str, candidates: list[str]) -> list[str]: ...

    def renew(self, worker_id: str, missions: list[str]) -> None: ...

    def release(self, worker_id: str, missions: list[str]) -> None: ...


class SoleWorkerClaims:
    """The only worker: every unfinished mission is its own; nothing to renew or release."""

    def claim(self, worker_id: str, candidates: list[str]) -> list[str]:
        return list(candidates)

    def renew(self, worker_id: str, missions: list[str]) -> None:
        return None

    def release(self, worker_id: str, missions: list[str]) -> None:
        return None


AdapterFactory = Callable[[str], SteppedAdapter]


@dataclass
class WorkerStats:
    """Counters the metrics endpoint reads."""

    ticks: int = 0
    missions_started: int = 0
    missions_interrupted: int = 0
    tick_rate: float = 0.0
    running: int = 0
    _window: tuple[float, int] = field(default=(0.0, 0))


class MissionWorker:
    """Drives every mission it claims (see module docstring). Run `run(stop)` in a thread."""

    def __init__(self, store: EventStore, adapter_factory: AdapterFactory, *, worker_id: str | None = None,
                 claims: MissionClaims | None = None, sim_speed: float = 0.0,
                 max_sim_time: float = 1800.0, idle_wait: float = 0.2) -> None:
        self.store = store
        self.adapter_factory = adapter_factory
        self.worker_id = worker_id or f"{socket.gethostname()}-{os.getpid()}"
        self.claims = claims or SoleWorkerClaims()
        self.sim_speed = sim_speed
        self.max_sim_time = max_sim_time
        self.idle_wait = idle_wait
        self.stats = WorkerStats()
        self.running: dict[str, MissionRunner] = {}
        self._known: dict[str, _Known] = {}
        self._position = 1
        self._scanned = False
        self._discovered = 0.0

    # -- the loop ---------------------------------------------------------------------

    def run(self, stop: threading.Event) -> None:
        """Drive missions until `stop` is set, then halt them and record WorkerStopped."""
        self._system(WorkerStarted(self.worker_id, socket.gethostname(), os.getpid()))
        log.info("worker.started", worker=self.worker_id)
        reason = "shutdown"
        try:
            while not stop.is_set():
                now = time.perf_counter()
                if not self.running or now - self._discovered >= DISCOVER_EVERY:
                    self.discover()
                    self._discovered = now
                if not self.running:
                    self.store.wait_for_events(self._position - 1, self.idle_wait)
                    continue
                self.tick_round(stop)
        except Exception as exc:  # the daemon logs and records why its worker died
            reason = f"error: {type(exc).__name__}: {exc}"
            log.exception("worker.failed", worker=self.worker_id)
            raise
        finally:
            self.halt_all()
            self._system(WorkerStopped(self.worker_id, reason))
            log.info("worker.stopped", worker=self.worker_id, reason=reason)

    def tick_round(self, stop: threading.Event) -> None:
        """One tick of every running mission, then pacing; returns early when `stop` is set."""
        started = time.perf_counter()
        period = 0.0
        for mission_id in sorted(self.running):
            if stop.is_set():
                return
            runner = self.running[mission_id]
            period = max(period, runner.policy.tick_period)
            try:
                done = runner.step()
            except Exception as exc:  # one mission's bug must not stop the others
                log.exception("mission.failed", mission=mission_id)
                self._abort(mission_id, f"worker error: {type(exc).__name__}: {exc}")
                done = True
            self.stats.ticks += 1
            if done:
                del self.running[mission_id]
                self._known[mission_id].finished = True
                self.claims.release(self.worker_id, [mission_id])
        self.stats.running = len(self.running)
        self._measure()
        if self.sim_speed > 0 and period > 0:
            stop.wait(max(0.0, period / self.sim_speed - (time.perf_counter() - started)))

    def halt_all(self) -> None:
        """Halt every running tree between ticks and record it; the missions stay unfinished."""
        for mission_id in sorted(self.running):
            try:
                self.running.pop(mission_id).halt()
            except OrchestratorError:
                log.exception("mission.halt_failed", mission=mission_id)
        self.claims.release(self.worker_id, list(self._known))

    # -- finding missions -------------------------------------------------------------

    def discover(self) -> None:
        """Fold new log records; start the goals accepted and not yet driven that we may claim.

        On the first scan (a restart) a mission that had started running but has no
        outcome is aborted with INTERRUPTED: a fresh simulation would not be where the
        log left the robot, so re-running its remaining ticks would not be that mission.
        """
        first = not self._scanned
        while True:
            batch = self.store.read_all(self._position, 5000, decode=False)
            if not batch:
                break
            for r in batch:
                if not r.stream_id.startswith("mission-"):
                    continue
                known = self._known.setdefault(r.stream_id.removeprefix("mission-"), _Known())
                known.version = r.stream_version
                if r.event_type == "GoalAccepted":
                    known.goal_version, known.goal_position = r.stream_version, r.position
                    known.robot = r.payload["robot"]
                elif r.event_type in ("MissionCompleted", "MissionAborted"):
                    known.finished = True
            self._position = batch[-1].position + 1
        self._scanned = True
        waiting = sorted((k.goal_position, m) for m, k in self._known.items()
                         if k.goal_version and not k.finished and m not in self.running)
        if not waiting:
            return
        # A robot does one mission at a time: later goals for it wait, in acceptance order.
        busy = {self._known[m].robot for m in self.running}
        for mission_id in self.claims.claim(self.worker_id, [m for _, m in waiting]):
            known = self._known[mission_id]
            if known.version > known.goal_version:
                if first:
                    self._abort(mission_id, INTERRUPTED)
                    self.stats.missions_interrupted += 1
                continue
            if known.robot in busy:
                continue
            busy.add(known.robot)
            self._start(mission_id)

    def _start(self, mission_id: str) -> None:
        stream = f"mission-{mission_id}"
        records = self.store.read_stream(stream)
        goal = next(r.event for r in records if r.event_type == "GoalAccepted")
        policy = next((r.event for r in records if isinstance(r.event, PolicyConfigured)), None)
        try:
            runner = MissionRunner(
                self.store, self.adapter_factory(goal.robot), mission_id=mission_id, robot=goal.robot,
                orders=[MissionOrder.from_payload(o) for o in goal.orders], policy=policy,
                max_sim_time=self.max_sim_time)
            runner.start(announce=False)
        except Exception as exc:  # noqa: BLE001 - a goal that cannot start is aborted, the rest go on
            log.warning("mission.not_started", mission=mission_id, error=str(exc))
            self._abort(mission_id, f"could not start: {exc}")
            return
        self.running[mission_id] = runner
        self.stats.missions_started += 1
        self.stats.running = len(self.running)
        log.info("mission.started", mission=mission_id, robot=goal.robot)

    def _abort(self, mission_id: str, reason: str) -> None:
        stream = f"mission-{mission_id}"
        self.store.append(stream, [MissionAborted(mission_id, reason)], ANY_VERSION,
                          command_id=f"abort-{mission_id}-{self.store.stream_version(stream)}",
                          correlation_id=mission_id)
        self._known.setdefault(mission_id, _Known()).finished = True

    def _system(self, event) -> None:  # noqa: ANN001 - a system Event
        self.store.append(SYSTEM_STREAM, [event], ANY_VERSION, correlation_id=self.worker_id)

    def _measure(self) -> None:
        now = time.perf_counter()
        since, ticks = self.stats._window
        if now - since >= 1.0:
            if since:
                self.stats.tick_rate = (self.stats.ticks - ticks) / (now - since)
            self.stats._window = (now, self.stats.ticks)


__all__ = ["INTERRUPTED", "MissionClaims", "MissionWorker", "SoleWorkerClaims", "WorkerStats"]
