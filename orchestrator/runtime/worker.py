"""A worker process's share of the fleet: the world, while it holds the world's lease, and the missions it leases.

Every tick period the worker that owns the world steps the simulation (`WorldHost`)
and publishes the world's sim time and poses in `live_state`; every worker then
ticks the missions it holds up to the world's sim time, each tick's events in one
fenced transaction (`runtime.appends.commit`, retried while the database is away).
The world's progress is the fleet's clock: while no one owns the world, no time
passes. Only the world's owner paces (`pace` sim seconds per wall second; 0 as
fast as it goes). A robot does one mission at a time: only the earliest unfinished
goal of each robot is eligible. A mission taken up is folded from the log
(`runtime.fold`) and goes on from where its last tick left it; the world taken up
is re-created where the log ends (`WorldHost.resume`); nothing is written twice.
What the worker knows of the log (`fleet_index`) starts from the newest index
checkpoint, which the world's owner writes every `index_checkpoint_every` positions,
so a worker's start does not grow with the log's age.
Leases (`world`, `mission:<id>`) are renewed every `heartbeat_every` wall seconds
without an event; a lease taken is a LeaseTaken event; a worker that lost a lease
drops what it held without writing to it. A worker looks for missions to take up at
every heartbeat, and in the step after it reads a goal, a mission's end or a change of
a mission's robot or a robot's service, so a goal posted to a running fleet starts
within a tick period or two (of the world's owner or of a worker driving missions).
"""

from __future__ import annotations

import os
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from orchestrator.dispatch.desk import DispatchDesk
from orchestrator.errors import FencingError, OrchestratorError, StoreUnavailable
from orchestrator.events import (
    GoalAccepted,
    MissionAborted,
    PolicyConfigured,
    WorkerStarted,
    WorkerStopped,
)
from orchestrator.knowledge.bootstrap import ensure_world_loaded
from orchestrator.knowledge.rules import RecoveryRules
from orchestrator.knowledge.scenario_world import world_for_scenario
from orchestrator.log import get_logger
from orchestrator.mission.state import MissionOrder
from orchestrator.planning import Planner
from orchestrator.planning.tiered import OptimalFirst
from orchestrator.runtime.appends import commit
from orchestrator.runtime.claims import WORLD_LEASE, Claims, default_claims, mission_lease
from orchestrator.runtime.driver import MissionDriver
from orchestrator.runtime.fleet_index import (
    CHECKPOINT,
    FleetIndex,
    KnownMission,
    readable_checkpoints,
    world_at,
)
from orchestrator.runtime.fold import fold_mission, mission_log
from orchestrator.runtime.lockstep import Lockstep, LogTail
from orchestrator.runtime.world import World, WorldFactory
from orchestrator.runtime.world_host import LiveFleet, WorldHost, WorldSettings
from orchestrator.store import ANY_VERSION, EventStore, Fence, NewEvent, RecordedEvent
from orchestrator.store.checkpoints import checkpoint_table
from orchestrator.store.live import LiveTable
from orchestrator.vocabulary import (
    DISPATCH_EVENT_TYPES,
    END_EVENT_TYPES,
    SYSTEM_STREAM,
    mission_of_stream,
    mission_stream,
    robot_stream,
)

log = get_logger("runtime.worker")

#: Wall seconds a paced world may fall behind before it stops trying to catch up (the pace restarts).
_MAX_LAG = 1.0
#: Wall seconds between the world owner's writes of its clock and poses to `live_state` (10 Hz).
_PUBLISH_EVERY = 0.1
#: Index checkpoints kept: a mission taken over folds its world from the newest one before its first tick.
_CHECKPOINTS_KEPT = 8
#: Record types after which the eligible missions may differ (a goal, a mission's robot, a robot's service,
#: a mission's end): a worker that reads one looks for work in the same step, not at its next heartbeat.
_ELIGIBILITY_TYPES = frozenset(
    {"GoalAccepted", "RobotStatusChanged", "RobotServiceChanged", *DISPATCH_EVENT_TYPES, *END_EVENT_TYPES}
)
#: Wall seconds between retries while the database is away (doubling up to the last).
_BACKOFF = (0.05, 0.1, 0.2, 0.5, 1.0, 2.0)


@dataclass(frozen=True, slots=True)
class FleetSource:
    """`fleet.source = sim:<scenario>`: the simulated fleet the daemon hosts (one world, every robot)."""

    scenario: str
    seed: int = 1


@dataclass
class WorkerStats:
    """Counters the metrics endpoint reads."""

    ticks: int = 0
    world_steps: int = 0
    missions_started: int = 0
    missions_resumed: int = 0
    leases_lost: int = 0
    store_retries: int = 0
    tick_rate: float = 0.0
    running: int = 0
    world_owner: bool = False
    sim_time: float = 0.0
    _window: tuple[float, int] = field(default=(0.0, 0))


class FleetWorker:
    """Runs the world (when it is this worker's) and this worker's missions (see module docstring)."""

    def __init__(
        self,
        store: EventStore,
        source: FleetSource,
        *,
        worker_id: str | None = None,
        claims: Claims | None = None,
        pace: float = 1.0,
        tick_period: float = 0.1,
        capacity: int = 64,
        heartbeat_every: float = 1.0,
        host_world: bool = True,
        settings: WorldSettings | None = None,
        live: LiveFleet | None = None,
        planner: Planner | None = None,
        rules: RecoveryRules | None = None,
        wall: Callable[[], float] = time.monotonic,
        world_factory: WorldFactory | None = None,
        index_checkpoint_every: int = 5000,
    ) -> None:
        self.store = store
        self.source = source
        self.worker_id = worker_id or f"{socket.gethostname()}-{os.getpid()}"
        self.claims = claims or default_claims(store)
        self.pace = pace
        self.tick_period = tick_period
        self.capacity = capacity
        self.heartbeat_every = heartbeat_every
        self.host_world = host_world
        self.settings = settings or WorldSettings()
        self.live = live or LiveFleet()
        self.live.pace = pace
        self.planner = planner
        self.rules = rules
        self.wall = wall
        #: Makes this worker's world when it takes the world's lease (default: the simulator of `source`).
        self.world_factory: WorldFactory = world_factory or self._simulated_world
        self.stats = WorkerStats()
        self.held: dict[str, Fence | None] = {}
        #: The fleet as the dispatcher sees it; the world's owner moves queued work with it (`_reassign`).
        self.dispatch = DispatchDesk(store)
        #: What this worker knows of the log (robots' worlds, the book, the missions): see `fleet_index`.
        self.index = FleetIndex(self.dispatch.book)
        self.index_checkpoint_every = index_checkpoint_every
        self._checkpoints = checkpoint_table(store)
        self._checkpointed = 0  # the position of the newest index checkpoint written or restored
        self._restored = False  # whether the index has looked for a checkpoint yet
        self.loop = Lockstep(
            store, None, tick_period=tick_period, planner=planner, rules=rules, writer=self._write,
            on_failure=self._failed, on_world_lost=lambda exc: self._lost(WORLD_LEASE, str(exc)), position=0,
        )  # fmt: skip
        self.loop.readers.append(self._index)
        self._live_table = _live_table(store)
        self._beat = -1e9
        self._clocked = False  # whether the loop's `now` follows a world yet
        self._loaded = False  # whether the log's world model is known to be loaded
        self._held_lock = threading.Lock()  # `held` is read by the lease renewals' thread
        self._lost_names: set[str] = set()
        self._pace_anchor: tuple[float, float] | None = None  # (wall, sim) the pace counts from
        self._published = -1e9
        self._look_for_work = False  # whether the log gained a record of `_ELIGIBILITY_TYPES` since the last look
        #: Missions leased and not yet looked at (`_take_leased`; the database may go away in between).
        self._untaken: list[str] = []
        #: Missions leased to be folded from the log, one a step (`_resume_next`), oldest goal first.
        self._to_resume: list[tuple[str, int]] = []

    @property
    def world(self) -> World | None:
        """The world this worker hosts (None: another worker owns it, or no one yet)."""
        return self.loop.world

    @property
    def drivers(self) -> dict[str, MissionDriver]:
        return self.loop.drivers

    # -- the loop ---------------------------------------------------------------------

    def run(self, stop: threading.Event) -> None:
        """Work until `stop` is set; then give the leases back and record WorkerStopped."""
        self._retry(lambda: self._system(WorkerStarted(self.worker_id, socket.gethostname(), os.getpid())), stop)
        log.info("worker.started", worker=self.worker_id)
        reason = "shutdown"
        renewer = threading.Thread(
            target=self._renew_forever, args=(stop,), name=f"{self.worker_id}-leases", daemon=True
        )
        renewer.start()
        try:
            while not stop.is_set():
                if self.wall() - self._beat >= self.heartbeat_every:
                    self._retry(self.heartbeat, stop)
                self._drop_lost()
                if not self._retry(lambda: self.step(stop), stop):
                    stop.wait(min(0.05, self.tick_period))
        except Exception as exc:  # the daemon logs and records why its worker died
            reason = f"error: {type(exc).__name__}: {exc}"
            log.exception("worker.failed", worker=self.worker_id)
            raise
        finally:
            self.stop_work()
            try:
                self._system(WorkerStopped(self.worker_id, reason))
            except OrchestratorError:
                log.warning("worker.stop_unrecorded", worker=self.worker_id, reason=reason)
            log.info("worker.stopped", worker=self.worker_id, reason=reason)

    def step(self, stop: threading.Event | None = None) -> bool:
        """One tick period of work: the world's step (if owned) and this worker's missions' ticks.

        Returns False when there was nothing to do (no world of its own, and no mission tick due).
        """
        loop = self.loop
        if loop.world is not None:
            self._pace(loop.now, stop)
            loop.step()
            if loop.world is None:  # lost to another worker during the step
                return True
            self.stats.world_steps += 1
            self.stats.sim_time = loop.now - self.tick_period
            self._reassign(self.stats.sim_time)
            self._publish(self.stats.sim_time)
            self._ended()
            self._discover_if_due()
            self._resume_next()
            return True
        resumed = self._resume_next()
        clock = self._clock()
        if clock is None or not loop.drivers:
            return resumed
        if not self._clocked:
            loop.now, self._clocked = clock, True
        ticked = False
        while loop.drivers and loop.now <= clock + 1e-9:
            loop.step()
            ticked = True
        self.stats.sim_time = loop.now - self.tick_period
        self._ended()
        self._discover_if_due()
        return ticked

    def heartbeat(self) -> None:
        """Renew the leases, drop what was lost, take the world if it is free, take up eligible missions."""
        self._beat = self.wall()
        if not self._loaded:
            # Idempotent: the first worker on an empty log loads the fleet's world model.
            ensure_world_loaded(self.store, world=world_for_scenario(self.source.scenario))
            self._loaded = True
        if not self._restored:
            self._restore_index()
        self._renew()
        self._drop_lost()
        if self.host_world and self.world is None:
            self._take_world()
        self._catch_up()
        if self.world is not None:
            self._checkpoint_index()
        self._look_for_work = False
        self._discover()
        self._resume_next()

    def _renew(self) -> None:
        with self._held_lock:
            held = dict(self.held)
        lost = self.claims.renew(self.worker_id, held)
        if lost:
            with self._held_lock:
                self._lost_names |= lost

    def _renew_forever(self, stop: threading.Event) -> None:
        """Renew the leases every heartbeat, whatever the loop is busy with (a plan, a world taken up):
        a long step must not cost the roles this worker holds."""
        while not stop.wait(self.heartbeat_every):
            try:
                self._renew()
            except StoreUnavailable as exc:
                self.stats.store_retries += 1
                log.warning("store.unavailable", worker=self.worker_id, during="lease renewal", error=str(exc))
            except OrchestratorError:
                log.exception("leases.renew_failed", worker=self.worker_id)

    def _drop_lost(self) -> None:
        """Drop, on the loop's thread, what the renewals found lost."""
        with self._held_lock:
            lost, self._lost_names = self._lost_names, set()
        for name in sorted(lost):
            if name in self.held:
                self._lost(name, "its lease expired and was not renewed in time")

    def stop_work(self) -> None:
        """Give every lease back (the missions and the world go on elsewhere, from the log)."""
        if self.loop.world is not None:
            try:
                self.loop.world.halt()  # a snapshot: the next owner re-simulates nothing
                self._checkpoint_index(force=True)
            except OrchestratorError as exc:
                log.warning("world.halt_unrecorded", worker=self.worker_id, error=str(exc))
        self.loop.drivers.clear()
        self.loop.fences.clear()
        self._to_resume.clear()
        self._untaken.clear()
        self.loop.world = None
        self.stats.world_owner = False
        with self._held_lock:
            held, self.held = self.held, {}
        try:
            self.claims.release(self.worker_id, held)
        except OrchestratorError:
            log.warning("worker.release_failed", worker=self.worker_id)
        self.claims.leave(self.worker_id)

    # -- the world ------------------------------------------------------------------------

    def _take_world(self) -> None:
        fence = self.claims.take(self.worker_id, [WORLD_LEASE], 1)
        if WORLD_LEASE not in fence:
            return
        with self._held_lock:
            self.held[WORLD_LEASE] = fence[WORLD_LEASE]
        started = time.perf_counter()
        try:
            world = self.world_factory(self.store, fence[WORLD_LEASE])
        except FencingError as exc:  # it took too long and another worker has the world now
            self._lost(WORLD_LEASE, str(exc))
            return
        self._install_world(world, "resumed" if world.resumed else "started", started)

    def _simulated_world(self, store: EventStore, fence: Fence | None) -> WorldHost:
        """The default world: the simulator of `source`, taken up where the log left it, else started."""
        from sim.scenario import load_scenario

        scenario = load_scenario(self.source.scenario)
        try:
            return WorldHost.resume(
                store, scenario, pace=self.pace, source=self.source.scenario, host=self.worker_id,
                fence=fence, settings=self.settings, live=self.live,
            )  # fmt: skip
        except OrchestratorError as exc:
            if "holds no world" not in str(exc):
                raise
        return WorldHost.start(
            store, scenario, self.source.seed, pace=self.pace, source=self.source.scenario,
            host=self.worker_id, fence=fence, settings=self.settings, live=self.live,
        )  # fmt: skip

    def _install_world(self, world: World, how: str, started: float) -> None:
        # The world takes up the log from where it has read; the loop's clock is the world's from now on.
        self.loop.world = world
        self.loop.now = world.now if not self._clocked else max(world.now, self.loop.now)
        if world.now < self.loop.now:
            world.catch_up_to(self.loop.now)  # missions ticked on a published clock ahead of the log
        self._clocked = True
        self.stats.world_owner = True
        self._pace_anchor = None
        log.info(
            "world.taken", worker=self.worker_id, how=how, sim_time=world.now,
            seconds=round(time.perf_counter() - started, 3),
        )  # fmt: skip

    def _pace(self, t: float, stop: threading.Event | None) -> None:
        if self.pace <= 0:
            return
        now = self.wall()
        if self._pace_anchor is None:
            self._pace_anchor = (now, t)
            return
        wall0, sim0 = self._pace_anchor
        due = wall0 + (t - sim0) / self.pace
        if now - due > _MAX_LAG:  # far behind (the machine was busy): count the pace from here
            self._pace_anchor = (now, t)
            return
        if due > now:
            if stop is not None:
                stop.wait(due - now)
            else:
                time.sleep(due - now)

    def _reassign(self, t: float) -> None:
        """Move the queued work of robots that may not work (the world's owner decides, fenced by its lease)."""
        moves = self.dispatch.reassign()
        if not moves:
            return
        for move in moves:  # one commit a mission: each is correlated with its own mission
            try:
                self._retry(
                    lambda m=move: commit(
                        self.store, {mission_stream(m.mission_id): [NewEvent(m, sim_time=t)]},
                        fence=self.held.get(WORLD_LEASE), correlation_id=m.mission_id,
                        command_id=f"reassign:{m.mission_id}:{m.inputs_through}",
                    )
                )  # fmt: skip
            except FencingError as exc:
                self._lost(WORLD_LEASE, str(exc))
                return
        self.loop.catch_up()
        log.info("dispatch.reassigned", missions=[m.mission_id for m in moves], robots=[m.robot for m in moves])

    def _publish(self, t: float) -> None:
        if self._live_table is None:
            return
        now = self.wall()
        if now - self._published < _PUBLISH_EVERY:
            return
        self._published = now
        fence = self.held.get(WORLD_LEASE)
        robots = {name: v.as_json() for name, v in self.live.robots.items()}
        self._live_table.put("world", fence.epoch if fence else 0, t, {"pace": self.pace, "robots": robots})

    def _clock(self) -> float | None:
        """The world's sim time as its owner last published it (None: no world yet)."""
        if self._live_table is None:
            return None
        value = self._live_table.get("world")
        return None if value is None else value.sim_time

    # -- missions ------------------------------------------------------------------------

    def _write(self, driver: MissionDriver, batches: dict[str, list[NewEvent]], command_id: str) -> None:
        """A tick's events, fenced by the mission's lease, retried while the database is away."""
        fence = self.held.get(mission_lease(driver.mission_id))
        self.stats.ticks += 1
        try:
            self._retry(
                lambda: commit(
                    self.store, batches, fence=fence, correlation_id=driver.mission_id, command_id=command_id
                )
            )
        except FencingError as exc:
            self._lost(mission_lease(driver.mission_id), str(exc))

    def _failed(self, driver: MissionDriver, exc: Exception) -> None:
        log.error("mission.failed", mission=driver.mission_id, error=f"{type(exc).__name__}: {exc}")
        reason = f"mission error: {type(exc).__name__}: {exc}"
        self._retry(lambda: self._abort(driver.mission_id, reason))

    def _ended(self) -> None:
        """Give back the leases of the missions the loop saw end."""
        for mission_id in list(self.loop.ended):
            self.loop.ended.pop(mission_id)
            self._done(mission_id)
        self.stats.running = len(self.loop.drivers)
        self._measure()

    def _discover(self) -> None:
        """Take up the eligible missions (the earliest unfinished goal of each robot) this worker may hold."""
        first: dict[str, str] = {}
        for _, mission_id in sorted(
            (k.goal_position, m) for m, k in self.index.known.items() if k.goal_position and not k.finished and k.robot
        ):
            first.setdefault(self.index.known[mission_id].robot, mission_id)
        # A robot that may not work (out of service, battery below the threshold) starts nothing new.
        wanted = sorted(
            mission_lease(m)
            for m in first.values()
            if mission_lease(m) not in self.held
            and (self.index.known[m].started or not self.dispatch.book.may_work(self.index.known[m].robot))
        )
        room = self.capacity - len(self.drivers) - len(self._to_resume) - len(self._untaken)
        if wanted and room > 0:
            for name, fence in sorted(self.claims.take(self.worker_id, wanted, room).items()):
                with self._held_lock:
                    self.held[name] = fence
                self._untaken.append(name.removeprefix("mission:"))
        self._take_leased()

    def _discover_if_due(self) -> None:
        """Look for work now if the log gained a goal, an end or a change of robot since the last look (a
        goal posted to an idle fleet starts in the next step, not up to a heartbeat later)."""
        if self._look_for_work and self._restored:
            self._look_for_work = False
            self._retry(self._discover)

    def _take_leased(self) -> None:
        while self._untaken:
            mission_id = self._untaken[0]
            if mission_lease(mission_id) in self.held:
                self._take(mission_id)  # the database away: it stays first, taken up at the next heartbeat
            self._untaken.pop(0)

    def _take(self, mission_id: str) -> None:
        """Start or fold a mission just leased, from what the log says now."""
        stream = self.store.read_stream(f"mission-{mission_id}")
        if any(r.event_type in END_EVENT_TYPES for r in stream):
            self.index.known[mission_id].finished = True
            self._release(mission_lease(mission_id))
            return
        goal = next(r for r in stream if isinstance(r.event, GoalAccepted))
        if any(r.event_type == "TreeTicked" for r in stream):
            # Folding a mission takes a while on an old log: one a step, so the world this worker
            # may have just taken up goes on moving its robots meanwhile.
            self._to_resume.append((mission_id, stream[0].position))
        else:
            self._start(mission_id, goal, stream)

    def _resume_next(self) -> bool:
        """Fold the next mission waiting to be taken up (if its lease is still held); whether one was."""
        while self._to_resume:
            mission_id, first_position = self._to_resume[0]
            if mission_lease(mission_id) not in self.held:  # lost meanwhile: another worker folds it
                self._to_resume.pop(0)
                continue
            self._resume(mission_id, first_position)  # the database away: it stays first, tried again
            self._to_resume.pop(0)
            return True
        return False

    def _start(self, mission_id: str, goal: RecordedEvent, stream: list[RecordedEvent]) -> None:
        event = goal.event
        assert isinstance(event, GoalAccepted)
        policy = next((r.event for r in stream if isinstance(r.event, PolicyConfigured)), PolicyConfigured())
        robot = next(
            (r.payload["robot"] for r in reversed(stream) if r.event_type in DISPATCH_EVENT_TYPES), event.robot
        )
        t = self._mission_time()
        try:
            driver = MissionDriver(
                mission_id=mission_id,
                robot=robot,
                orders=[MissionOrder.from_payload(o) for o in event.orders],
                policy=policy,
                world=self.index.worlds.copy(robot),
                position=self.loop.tail.last,
                started_at=t,
                planner=self.planner,
                rules=self.rules,
            )
        except OrchestratorError as exc:
            log.warning("mission.not_started", mission=mission_id, error=str(exc))
            self._abort(mission_id, f"could not start: {exc}")
            return
        driver.fold_mission_inputs(r for r in stream if r.position > goal.position)
        self.loop.add(driver, self.held.get(mission_lease(mission_id)))
        self.stats.missions_started += 1
        log.info("mission.started", mission=mission_id, robot=robot, worker=self.worker_id)

    def _resume(self, mission_id: str, first_position: int) -> None:
        began = time.perf_counter()
        records = self.store.read_all(first_position)
        try:
            mlog = mission_log(records, mission_id)
            world = world_at(self.store, mlog.ticks[0].inputs_through, mlog.robot, worker=self.worker_id)
            result = fold_mission(
                records, mission_id, rules=self.rules, live_planner=self.planner or OptimalFirst(), log=mlog, world=world,
            )  # fmt: skip
        except StoreUnavailable:
            raise  # the database, not the mission: retried
        except OrchestratorError as exc:
            log.warning("mission.not_resumed", mission=mission_id, error=str(exc))
            self._abort(mission_id, f"could not resume: {exc}")
            return
        if result.divergence is not None or result.driver is None:
            why = result.divergence.describe() if result.divergence else "nothing to resume"
            log.warning("mission.not_resumed", mission=mission_id, error=why)
            self._abort(mission_id, f"could not resume: {why}")
            return
        driver = result.driver
        driver.fold(r for r in self.store.read_all(driver.position + 1) if r.position <= self.loop.tail.last)
        self.loop.add(driver, self.held.get(mission_lease(mission_id)))
        self.stats.missions_resumed += 1
        log.info(
            "mission.resumed", mission=mission_id, worker=self.worker_id, ticks=result.ticks,
            seconds=round(time.perf_counter() - began, 3),
        )  # fmt: skip

    def _mission_time(self) -> float:
        """The sim time a mission taken up now first ticks at."""
        if self._clocked:
            return self.loop.now
        clock = self._clock()
        return 0.0 if clock is None else clock

    def _done(self, mission_id: str) -> None:
        self.loop.drop(mission_id)
        self.index.known.setdefault(mission_id, KnownMission()).finished = True
        self._release(mission_lease(mission_id))

    def _release(self, name: str) -> None:
        with self._held_lock:
            if name not in self.held:
                return
            fence = self.held.pop(name)
        self.claims.release(self.worker_id, {name: fence})

    def _lost(self, name: str, why: str) -> None:
        """Drop what a lease held once it went to another worker: no event (it would be refused)."""
        with self._held_lock:
            self.held.pop(name, None)
        self.stats.leases_lost += 1
        if name == WORLD_LEASE:
            self.loop.world = None
            self.stats.world_owner = False
        else:
            self.loop.drop(name.removeprefix("mission:"))
        log.warning("lease.lost", lease=name, worker=self.worker_id, reason=why)

    def _abort(self, mission_id: str, reason: str) -> None:
        stream = f"mission-{mission_id}"
        try:
            self.store.append(
                stream,
                [MissionAborted(mission_id, reason)],
                ANY_VERSION,
                command_id=f"abort-{mission_id}",
                correlation_id=mission_id,
                fence=self.held.get(mission_lease(mission_id)),
            )
        except FencingError as exc:
            self._lost(mission_lease(mission_id), str(exc))
            return
        self._done(mission_id)

    # -- the log ------------------------------------------------------------------------

    def _catch_up(self) -> None:
        self.loop.catch_up()

    def _index(self, new: list[RecordedEvent]) -> None:
        """Fold records the loop read into the index; drop the missions held here that someone else ended."""
        self.index.fold(new)
        if not self._look_for_work:
            self._look_for_work = any(r.event_type in _ELIGIBILITY_TYPES for r in new)
        for r in new:
            if r.event_type in END_EVENT_TYPES:
                mission_id = mission_of_stream(r.stream_id)
                if mission_id in self.loop.drivers and r.correlation_id != mission_id:
                    self._done(mission_id)  # ended by someone else (an operator's abort)

    def _restore_index(self) -> None:
        """Start the index (and the loop's reading) at the newest checkpoint it can restore, not at 0.

        Looked for once; the database away raises StoreUnavailable, and the next heartbeat looks again.
        """
        if self._checkpoints is None or self.loop.tail.last > 0 or self.index.position > 0:
            self._restored = True
            return
        began = time.perf_counter()
        policy = self.dispatch.book.policy
        kept = readable_checkpoints(
            self._checkpoints, self.store.last_position(), lambda d: FleetIndex.decode(d, policy), worker=self.worker_id
        )
        found = next(kept, None)
        self._restored = True
        if found is None:
            return
        _, index = found
        self.index, self.dispatch.book = index, index.book
        self.loop.tail = LogTail(self.store, index.position)
        self._checkpointed = index.position
        log.info(
            "index.restored", worker=self.worker_id, position=index.position,
            seconds=round(time.perf_counter() - began, 3),
        )  # fmt: skip

    def _checkpoint_index(self, force: bool = False) -> None:
        """Write the index as a checkpoint when it has folded `index_checkpoint_every` positions since the last."""
        if self._checkpoints is None or self.index.position <= self._checkpointed:
            return
        if not force and self.index.position - self._checkpointed < self.index_checkpoint_every:
            return
        self._checkpoints.put(CHECKPOINT, self.index.position, self.index.encode(), keep=_CHECKPOINTS_KEPT)
        self._checkpointed = self.index.position

    def _retry(self, work: Callable[[], object], stop: threading.Event | None = None):
        """Run `work`, retrying while the database is away (StoreUnavailable), with backoff; never gives up
        on an infrastructure error (the mission waits), re-raises everything else."""
        attempt = 0
        while True:
            try:
                return work()
            except StoreUnavailable as exc:
                delay = _BACKOFF[min(attempt, len(_BACKOFF) - 1)]
                attempt += 1
                self.stats.store_retries += 1
                log.warning("store.unavailable", worker=self.worker_id, attempt=attempt, error=str(exc))
                if stop is not None and stop.wait(delay):
                    return None
                if stop is None:
                    time.sleep(delay)

    def _system(self, event) -> None:
        self.store.append(SYSTEM_STREAM, [event], ANY_VERSION, correlation_id=self.worker_id)

    def _measure(self) -> None:
        now = self.wall()
        since, ticks = self.stats._window
        if now - since >= 1.0:
            if since:
                self.stats.tick_rate = (self.stats.ticks - ticks) / (now - since)
            self.stats._window = (now, self.stats.ticks)


def _live_table(store: EventStore) -> LiveTable | None:
    try:
        return LiveTable(store)
    except OrchestratorError:
        return None


__all__ = ["FleetSource", "FleetWorker", "WorkerStats", "robot_stream"]
