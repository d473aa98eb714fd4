"""The worker loop: claims unfinished missions from the log and drives them tick by tick.

One `MissionWorker` interleaves its missions one tick each (round-robin), paced
to `sim_speed` x real time or in fast-forward, and stops between ticks: running
trees are halted and recorded, then `WorkerStopped` goes to `system`. A robot
does one mission at a time: only the earliest unfinished goal of each robot is
eligible, whichever worker holds it. Which eligible missions a worker may drive
is asked of a `MissionClaims` object: `LeasedClaims` (the `leases` table, any
number of workers on one database) or `SoleWorkerClaims` (every mission, no
fencing; for a store without a lease table). A claimed mission is read afresh:
never started, it gets a simulation (`SimulationStarted`) and a runner; started,
it is resumed from its log (`orchestrator.replay.resume`), by this worker after a
restart or by another after this one died. Every append of a claimed mission is
fenced by its lease, so a worker that lost a lease cannot write to that mission
again. Every `heartbeat_every` seconds the worker renews its leases, drops the
missions it lost, and records a `WorkerHeartbeat`. It is not the HTTP layer.
"""

from __future__ import annotations

import os
import socket
import threading
import time
from dataclasses import dataclass, field
from typing import Protocol

from orchestrator.errors import FencingError, OrchestratorError
from orchestrator.events import (
    LeaseTaken,
    MissionAborted,
    PolicyConfigured,
    WorkerHeartbeat,
    WorkerStarted,
    WorkerStopped,
    decode_event,
    end_event_types,
)
from orchestrator.knowledge.bootstrap import ensure_world_loaded
from orchestrator.knowledge.world import WorldModel
from orchestrator.log import get_logger
from orchestrator.mission.runner import MissionRunner
from orchestrator.mission.simulation import SimulatedFleet, start_simulation
from orchestrator.mission.state import MissionOrder
from orchestrator.replay.history import world_streams
from orchestrator.replay.resume import MissionStore, ResumeDiverged, resume_runner
from orchestrator.store import ANY_VERSION, EventStore, Fence
from orchestrator.store.leases import MISSION_LEASE, LeaseTable

SYSTEM_STREAM = "system"
_ENDS = end_event_types()
#: Wall seconds between looks for new goals while missions run (a look is one log query).
DISCOVER_EVERY = 0.05
#: Why a mission started before simulations were recorded is aborted when it is found unfinished.
INTERRUPTED = (
    "interrupted: its worker stopped mid-run and the log holds no SimulationStarted for it "
    "(it was started by an older version), so its simulation cannot be re-created"
)

log = get_logger("service.worker")


@dataclass(slots=True)
class _Known:
    """What the worker's scan of the log learned about one mission."""

    goal_position: int = 0
    robot: str = ""
    finished: bool = False


class MissionClaims(Protocol):
    """Which eligible missions a worker may drive, and the fence its appends for each carry."""

    def claim(self, worker_id: str, candidates: list[str], limit: int) -> dict[str, Fence | None]: ...

    def renew(self, worker_id: str, held: dict[str, Fence | None]) -> set[str]: ...

    def release(self, worker_id: str, held: dict[str, Fence | None]) -> None: ...


class SoleWorkerClaims:
    """The only worker: every eligible mission is its own, unfenced; nothing to renew or release."""

    def claim(self, worker_id: str, candidates: list[str], limit: int) -> dict[str, Fence | None]:
        return dict.fromkeys(candidates[:limit])

    def renew(self, worker_id: str, held: dict[str, Fence | None]) -> set[str]:
        return set()

    def release(self, worker_id: str, held: dict[str, Fence | None]) -> None:
        return None


class LeasedClaims:
    """Missions leased in the store's `leases` table (`mission:<id>`), `ttl` seconds at a time.

    A lease taken (fresh, released or expired) is recorded as `LeaseTaken` in `system`.
    """

    def __init__(self, store: EventStore, *, ttl: float = 10.0) -> None:
        self.store = store
        self.table = LeaseTable(store)
        self.ttl = ttl

    def claim(self, worker_id: str, candidates: list[str], limit: int) -> dict[str, Fence | None]:
        if limit <= 0 or not candidates:
            return {}
        taken = self.table.acquire(worker_id, [MISSION_LEASE + m for m in candidates], self.ttl, limit=limit)
        out: dict[str, Fence | None] = {}
        for item in taken:
            out[item.lease.name.removeprefix(MISSION_LEASE)] = item.lease.fence
            if item.previous_holder != worker_id:
                self.store.append(
                    SYSTEM_STREAM,
                    [LeaseTaken(item.lease.name, worker_id, item.lease.epoch, item.previous_holder)],
                    ANY_VERSION,
                    correlation_id=worker_id,
                )
        return out

    def renew(self, worker_id: str, held: dict[str, Fence | None]) -> set[str]:
        lost = self.table.renew(worker_id, {MISSION_LEASE + m: f.epoch for m, f in held.items() if f}, self.ttl)
        return {name.removeprefix(MISSION_LEASE) for name in lost}

    def release(self, worker_id: str, held: dict[str, Fence | None]) -> None:
        self.table.release(worker_id, {MISSION_LEASE + m: f.epoch for m, f in held.items() if f})


def default_claims(store: EventStore, ttl: float = 10.0) -> MissionClaims:
    """Leases where the store has a lease table (SQL stores), else the sole-worker claims."""
    try:
        return LeasedClaims(store, ttl=ttl)
    except OrchestratorError:
        return SoleWorkerClaims()


@dataclass
class WorkerStats:
    """Counters the metrics endpoint reads."""

    ticks: int = 0
    missions_started: int = 0
    missions_resumed: int = 0
    missions_interrupted: int = 0
    leases_lost: int = 0
    tick_rate: float = 0.0
    running: int = 0
    _window: tuple[float, int] = field(default=(0.0, 0))


class MissionWorker:
    """Drives every mission it claims (see module docstring). Run `run(stop)` in a thread."""

    def __init__(
        self,
        store: EventStore,
        fleet: SimulatedFleet,
        *,
        worker_id: str | None = None,
        claims: MissionClaims | None = None,
        sim_speed: float = 0.0,
        idle_wait: float = 0.2,
        heartbeat_every: float = 3.0,
        capacity: int = 16,
    ) -> None:
        self.store = store
        self.fleet = fleet
        self.worker_id = worker_id or f"{socket.gethostname()}-{os.getpid()}"
        self.claims = claims or default_claims(store)
        self.sim_speed = sim_speed
        self.idle_wait = idle_wait
        self.heartbeat_every = heartbeat_every
        #: Missions this worker drives at most at once.
        self.capacity = capacity
        self.stats = WorkerStats()
        self.running: dict[str, MissionRunner] = {}
        #: The fence of every mission this worker holds (running, or being re-made).
        self.held: dict[str, Fence | None] = {}
        self._known: dict[str, _Known] = {}
        #: The world as the log says at `_position - 1`, folded as the log grows (copied for each mission).
        self._world: WorldModel | None = None
        self._position = 1
        self._discovered = 0.0
        self._beat = time.perf_counter()
        self._asked: tuple[tuple[str, ...], int] = ((), 0)
        self._asked_at = 0.0

    # -- the loop ---------------------------------------------------------------------

    def run(self, stop: threading.Event) -> None:
        """Drive missions until `stop` is set, then halt them and record WorkerStopped."""
        self._system(WorkerStarted(self.worker_id, socket.gethostname(), os.getpid()))
        log.info("worker.started", worker=self.worker_id)
        reason = "shutdown"
        try:
            while not stop.is_set():
                now = time.perf_counter()
                if now - self._beat >= self.heartbeat_every:
                    self.heartbeat()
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
            except FencingError as exc:  # another worker holds it now: it goes on there, from the log
                self._lost(mission_id, str(exc))
                continue
            except Exception as exc:  # one mission's bug must not stop the others
                log.exception("mission.failed", mission=mission_id)
                self._abort(mission_id, f"worker error: {type(exc).__name__}: {exc}")
                done = True
            self.stats.ticks += 1
            if done:
                self._done(mission_id)
        self.stats.running = len(self.running)
        self._measure()
        if self.sim_speed > 0 and period > 0:
            stop.wait(max(0.0, period / self.sim_speed - (time.perf_counter() - started)))

    def heartbeat(self) -> None:
        """Renew this worker's leases, drop the missions it lost, record a WorkerHeartbeat."""
        self._beat = time.perf_counter()
        for mission_id in sorted(self.claims.renew(self.worker_id, self.held)):
            self._lost(mission_id, "its lease expired and was not renewed in time")
        self._system(WorkerHeartbeat(self.worker_id, tuple(sorted(self.held))))

    def halt_all(self) -> None:
        """Halt every running tree between ticks and record it; the missions stay unfinished."""
        for mission_id in sorted(self.running):
            try:
                self.running.pop(mission_id).halt(self.worker_id, "its worker stopped")
            except FencingError:
                log.warning("mission.halt_refused", mission=mission_id, worker=self.worker_id)
            except OrchestratorError:
                log.exception("mission.halt_failed", mission=mission_id)
        self.claims.release(self.worker_id, self.held)
        self.held.clear()

    # -- finding missions -------------------------------------------------------------

    def discover(self) -> None:
        """Fold new log records; claim the eligible missions (see module docstring) and start or resume them."""
        self._scan()
        first: dict[str, str] = {}  # robot -> its earliest unfinished mission
        for _goal_position, mission_id in sorted(
            (k.goal_position, m) for m, k in self._known.items() if k.goal_position and not k.finished
        ):
            first.setdefault(self._known[mission_id].robot, mission_id)
        candidates = sorted(m for m in first.values() if m not in self.held)
        if not candidates:
            return
        # Candidates another worker holds only come free by expiry: ask again each heartbeat,
        # not at every look for new goals.
        asked = (tuple(candidates), len(self.held))
        if asked == self._asked and time.perf_counter() - self._asked_at < self.heartbeat_every:
            return
        self._asked, self._asked_at = asked, time.perf_counter()
        claimed = self.claims.claim(self.worker_id, candidates, self.capacity - len(self.held))
        for mission_id, fence in sorted(claimed.items()):
            self.held[mission_id] = fence
            self._take(mission_id, fence)

    def _scan(self) -> None:
        """Fold the log's new records: missions' goals and ends, and the world (decoding only its events)."""
        while True:
            batch = self.store.read_all(self._position, 5000, decode=False)
            if not batch:
                break
            for r in batch:
                if world_streams(r.stream_id):
                    if r.event_type == "WorldLoaded" and self._world is None:
                        self._world = WorldModel()
                    if self._world is not None:
                        self._world.apply(
                            decode_event(r.event_type, r.schema_version, r.payload, r.position), r.position
                        )
                    continue
                if not r.stream_id.startswith("mission-"):
                    continue
                mission_id = r.stream_id.removeprefix("mission-")
                known = self._known.setdefault(mission_id, _Known())
                if r.event_type == "GoalAccepted":
                    known.goal_position, known.robot = r.position, r.payload["robot"]
                elif r.event_type in _ENDS:
                    known.finished = True
                    if mission_id in self.running:  # ended by someone else (an operator's abort)
                        self._done(mission_id)
            self._position = batch[-1].position + 1

    def world_now(self) -> tuple[WorldModel, int]:
        """A private copy of the world as the log says now, and the position it is at."""
        ensure_world_loaded(self.store)
        self._scan()
        if self._world is None:
            raise OrchestratorError(f"{self.store.url_for_display}: the log holds no WorldLoaded event")
        return self._world.copy(), self._position - 1

    def _take(self, mission_id: str, fence: Fence | None) -> None:
        """Start or resume a mission just claimed, from what the log says now (another worker may have moved it on)."""
        records = self.store.read_stream(f"mission-{mission_id}")
        if any(r.event_type in _ENDS for r in records):
            self._known[mission_id].finished = True
            self._release(mission_id)
            return
        if any(r.event_type == "SimulationStarted" for r in records):
            self._resume(mission_id, fence)
        elif any(r.event_type not in ("PolicyConfigured", "GoalAccepted") for r in records):
            self._abort(mission_id, INTERRUPTED)
            self.stats.missions_interrupted += 1
            self._release(mission_id)
        else:
            self._start(mission_id, fence, records)

    def _start(self, mission_id: str, fence: Fence | None, records) -> None:
        stream = f"mission-{mission_id}"
        goal = next(r.event for r in records if r.event_type == "GoalAccepted")
        policy = next((r.event for r in records if isinstance(r.event, PolicyConfigured)), None)
        try:
            world, world_position = self.world_now()
            started = self.fleet.begin(mission_id, world_position)
            adapter = start_simulation(started, world, goal.robot)
            view = MissionStore(self.store, fence, mission_id=mission_id)
            view.append(stream, [started], records[-1].stream_version, correlation_id=mission_id)
            runner = MissionRunner(
                view,
                adapter,
                mission_id=mission_id,
                robot=goal.robot,
                orders=[MissionOrder.from_payload(o) for o in goal.orders],
                policy=policy,
                max_sim_time=started.max_sim_time,
                world=world,
            )
            runner.start(announce=False)
        except FencingError as exc:
            self._lost(mission_id, str(exc))
            return
        except Exception as exc:
            log.warning("mission.not_started", mission=mission_id, error=str(exc))
            self._abort(mission_id, f"could not start: {exc}")
            self._release(mission_id)
            return
        self.running[mission_id] = runner
        self.stats.missions_started += 1
        self.stats.running = len(self.running)
        log.info("mission.started", mission=mission_id, robot=goal.robot, worker=self.worker_id)

    def _resume(self, mission_id: str, fence: Fence | None) -> None:
        began = time.perf_counter()
        try:
            runner = resume_runner(self.store, mission_id, fence, heartbeat=self.heartbeat)
        except FencingError as exc:
            self._lost(mission_id, str(exc))
            return
        except (ResumeDiverged, OrchestratorError) as exc:
            log.warning("mission.not_resumed", mission=mission_id, error=str(exc))
            self._abort(mission_id, f"could not resume: {exc}")
            self._release(mission_id)
            return
        self.running[mission_id] = runner
        self.stats.missions_resumed += 1
        self.stats.running = len(self.running)
        log.info(
            "mission.resumed",
            mission=mission_id,
            worker=self.worker_id,
            sim_time=runner.adapter.now(),
            remade_events=runner.store.remade,
            seconds=round(time.perf_counter() - began, 3),
        )

    def _done(self, mission_id: str) -> None:
        self.running.pop(mission_id, None)
        self._known.setdefault(mission_id, _Known()).finished = True
        self._release(mission_id)

    def _release(self, mission_id: str) -> None:
        if mission_id in self.held:
            self.claims.release(self.worker_id, {mission_id: self.held.pop(mission_id)})

    def _lost(self, mission_id: str, why: str) -> None:
        """Drop a mission whose lease went to another worker: no halt, no event (they would be refused)."""
        self.running.pop(mission_id, None)
        self.held.pop(mission_id, None)
        self.stats.leases_lost += 1
        log.warning("mission.lease_lost", mission=mission_id, worker=self.worker_id, reason=why)

    def _abort(self, mission_id: str, reason: str) -> None:
        stream = f"mission-{mission_id}"
        try:
            self.store.append(
                stream,
                [MissionAborted(mission_id, reason)],
                ANY_VERSION,
                command_id=f"abort-{mission_id}-{self.store.stream_version(stream)}",
                correlation_id=mission_id,
                fence=self.held.get(mission_id),
            )
        except FencingError as exc:
            self._lost(mission_id, str(exc))
            return
        self._known.setdefault(mission_id, _Known()).finished = True

    def _system(self, event) -> None:
        self.store.append(SYSTEM_STREAM, [event], ANY_VERSION, correlation_id=self.worker_id)

    def _measure(self) -> None:
        now = time.perf_counter()
        since, ticks = self.stats._window
        if now - since >= 1.0:
            if since:
                self.stats.tick_rate = (self.stats.ticks - ticks) / (now - since)
            self.stats._window = (now, self.stats.ticks)


__all__ = [
    "INTERRUPTED",
    "LeasedClaims",
    "MissionClaims",
    "MissionWorker",
    "SoleWorkerClaims",
    "WorkerStats",
    "default_claims",
]
