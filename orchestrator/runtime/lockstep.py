"""The world and its missions in one process, in a fixed order: the same seed gives the same log.

Each step of `tick_period` sim seconds: the log's new records are read; the world
host (if this process owns the world) takes up the commands among them and runs the
simulation to the step's time, appending what happened, which is read back; the
script's inputs that are due are appended; then every mission, in order of its id,
takes in what was read and ticks, each tick written in one transaction. Missions see
each other's events from the next step on (the order is fixed, so the log is too).
Nothing here reads a clock: at `--pace max` (tests, case studies, what-if) the loop
runs as fast as it can, and a paced caller sleeps between steps
(`orchestrator.runtime.worker`).
"""

from __future__ import annotations

import bisect
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from orchestrator.errors import FencingError
from orchestrator.events import GoalAccepted, PolicyConfigured
from orchestrator.knowledge.rules import RecoveryRules
from orchestrator.knowledge.world import WorldModel
from orchestrator.mission.state import MissionOrder
from orchestrator.planning import Planner
from orchestrator.runtime.appends import commit
from orchestrator.runtime.driver import MissionDriver
from orchestrator.runtime.scripts import Script
from orchestrator.runtime.world import World
from orchestrator.store import EventStore, Fence, NewEvent, RecordedEvent
from orchestrator.vocabulary import mission_stream


@dataclass(slots=True)
class MissionEnd:
    """How a mission driven by the loop ended."""

    mission_id: str
    outcome: str
    delivered: tuple[str, ...]
    sim_time: float
    ticks: int


class LogTail:
    """The log after a position, read once and shared by the world and every mission of a loop."""

    def __init__(self, store: EventStore, position: int) -> None:
        self.store = store
        self.records: list[RecordedEvent] = []
        self._positions: list[int] = []
        self.last = position

    def catch_up(self) -> None:
        """Read what was appended since the last read."""
        new = self.store.read_all(self.last + 1)
        if new:
            self.records.extend(new)
            self._positions.extend(r.position for r in new)
            self.last = new[-1].position

    def after(self, position: int) -> list[RecordedEvent]:
        """The records with positions > `position` read so far."""
        return self.records[bisect.bisect_right(self._positions, position) :]

    def trim(self, position: int) -> None:
        """Forget the records every reader has passed."""
        drop = bisect.bisect_right(self._positions, position)
        if drop:
            del self.records[:drop], self._positions[:drop]


#: Writes one tick's events: (driver, events by stream in order, command id). The default commits them.
TickWriter = Callable[[MissionDriver, dict[str, list[NewEvent]], str], None]
#: Told of a mission whose tick raised (a bug of the mission's code, never the database: a tick does no I/O).
TickFailed = Callable[[MissionDriver, Exception], None]


class Lockstep:
    """Steps a World (when this process owns it) and MissionDrivers together (see module docstring).

    The same loop serves the case studies and what-if (in memory or on a log of their
    own) and a daemon's worker, which plugs in fenced, retried writes (`writer`) and
    what to do with a mission that failed (`on_failure`; default: re-raise).
    """

    def __init__(
        self,
        store: EventStore,
        world: World | None,
        *,
        tick_period: float = 0.1,
        script: Script | None = None,
        planner: Planner | None = None,
        rules: RecoveryRules | None = None,
        writer: TickWriter | None = None,
        on_failure: TickFailed | None = None,
        on_world_lost: Callable[[FencingError], None] | None = None,
        position: int | None = None,
    ) -> None:
        self.store = store
        self.world = world
        self.tick_period = tick_period
        self.script = script or Script()
        self.planner = planner
        self.rules = rules
        self.writer = writer or self._commit
        self.on_failure = on_failure
        self.on_world_lost = on_world_lost
        self.drivers: dict[str, MissionDriver] = {}
        self.fences: dict[str, Fence | None] = {}
        self.ended: dict[str, MissionEnd] = {}
        self.now = world.now if world is not None else 0.0
        start = store.last_position() if position is None else position
        self.tail = LogTail(store, start)
        if world is not None:
            world.position = max(world.position, start)
        #: Called with the records each catch-up read (a worker folds them into its indexes).
        self.readers: list[Callable[[list[RecordedEvent]], None]] = []

    # -- missions ------------------------------------------------------------------------

    def start_mission(
        self,
        mission_id: str,
        robot: str,
        orders: Sequence[MissionOrder],
        policy: PolicyConfigured,
        *,
        tree_file: str | None = None,
    ) -> MissionDriver:
        """Accept a goal now (PolicyConfigured and GoalAccepted) and drive it from the next step."""
        goal = GoalAccepted(mission_id, robot, tuple(o.payload() for o in orders))
        positions = commit(
            self.store,
            {mission_stream(mission_id): [NewEvent(policy, self.now), NewEvent(goal, self.now)]},
            correlation_id=mission_id,
            expected={mission_stream(mission_id): 0},
        )
        position = positions[mission_stream(mission_id)][-1]
        world = WorldModel.from_store(self.store, position, robots=(robot,))
        driver = MissionDriver(
            mission_id=mission_id,
            robot=robot,
            orders=orders,
            policy=policy,
            world=world,
            position=position,
            started_at=self.now,
            planner=self.planner,
            rules=self.rules,
            tree_file=tree_file,
        )
        self.add(driver)
        return driver

    def add(self, driver: MissionDriver, fence: Fence | None = None) -> None:
        self.drivers[driver.mission_id] = driver
        self.fences[driver.mission_id] = fence

    def drop(self, mission_id: str) -> MissionDriver | None:
        """Stop driving a mission (its lease went elsewhere); nothing is written."""
        self.fences.pop(mission_id, None)
        return self.drivers.pop(mission_id, None)

    # -- stepping ----------------------------------------------------------------------

    def step(self, t: float | None = None) -> None:
        """One tick period at sim time `t` (default: the loop's `now`; see module docstring)."""
        t = self.now if t is None else t
        self.catch_up()
        if self.world is not None:
            try:
                self.world.step_to(t, self.tail.after(self.world.position))
            except FencingError as exc:  # another process owns the world now: it goes on there
                if self.on_world_lost is None:
                    raise
                self.world = None
                self.on_world_lost(exc)
            self.catch_up()
        due = self.script.due(t)
        if due:
            batches: dict[str, list[NewEvent]] = {}
            for item in due:
                batches.setdefault(item.stream_id, []).append(NewEvent(item.event, sim_time=t))
            commit(self.store, batches)
            self.catch_up()
        for mission_id in sorted(self.drivers):
            driver = self.drivers.get(mission_id)
            if driver is None:
                continue
            try:
                driver.fold(self.tail.after(driver.position))
                out = driver.tick(t)
            except Exception as exc:
                if self.on_failure is None:
                    raise
                self.drop(mission_id)
                self.on_failure(driver, exc)
                continue
            if not out.empty:
                batches = {s: [NewEvent(e, sim_time=t) for e in events] for s, events in out.batches(driver.stream)}
                # One command id a tick: a write retried after a lost answer is not written twice.
                self.writer(driver, batches, f"tick:{driver.mission_id}:{driver.tree.tick_count}")
                if any(stream != driver.stream for stream in batches):
                    # What it wrote to the world (a reservation, an inventory change) is seen by the missions
                    # ticked after it in this step: two plans never hold the same component.
                    self.catch_up()
            if out.finished and mission_id in self.drivers:
                self._end(driver, t)
        keep = [d.position for d in self.drivers.values()]
        if self.world is not None:
            keep.append(self.world.position)
        self.tail.trim(min([*keep, self.tail.last]))
        self.now = t + self.tick_period

    def run(self, until: Callable[[], bool] | None = None, max_sim_time: float | None = None) -> None:
        """Step until `until()` holds (default: every mission has ended) or `max_sim_time` passes."""
        done = until or (lambda: not self.drivers)
        while not done():
            if max_sim_time is not None and self.now > max_sim_time + 1e-9:
                return
            self.step()

    def catch_up(self) -> list[RecordedEvent]:
        """Read what the log gained since the last read; the script and the readers see it."""
        before = self.tail.last
        self.tail.catch_up()
        new = self.tail.after(before)
        if new:
            if self.script.responders:
                for record in new:
                    if record.event is not None:
                        self.script.saw(record.event, record.sim_time or 0.0)
            for reader in self.readers:
                reader(new)
        return new

    def _commit(self, driver: MissionDriver, batches: dict[str, list[NewEvent]], command_id: str) -> None:
        commit(
            self.store, batches, fence=self.fences.get(driver.mission_id), correlation_id=driver.mission_id,
            command_id=command_id,
        )  # fmt: skip

    def _end(self, driver: MissionDriver, t: float) -> None:
        self.drop(driver.mission_id)
        state = driver.ctx.state
        self.ended[driver.mission_id] = MissionEnd(
            driver.mission_id, state.outcome or "aborted", tuple(sorted(state.delivered)), t, driver.ticks
        )


__all__ = ["Lockstep", "LogTail", "MissionEnd", "TickFailed", "TickWriter"]
