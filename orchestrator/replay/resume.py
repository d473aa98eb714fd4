"""Resume a mission another worker left unfinished: run it again from its log, then carry on live.

The simulator is deterministic and every input a mission used is in the log (its
goal and policy, the `SimulationStarted` that re-creates its simulation, operator
answers on the world stream), so the way back to where the mission stood is to
run it again from the start, as a workflow engine replays a workflow's history:
each append the re-run makes is checked against the mission's recorded events
instead of written (`MissionStore` while its journal lasts), planner questions
get their recorded answers, halts recorded by a stopping worker are repeated at
their sim time, and reads of the world stream see the log as it stood at that
point. Once the journal is used up the same runner, tree and simulation go on
writing to the log, fenced by the new worker's lease. A re-run that appends
something else than the log holds raises ResumeDiverged (the code changed, or
the log is not this code's), and the mission is aborted with that reason.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from orchestrator.errors import OrchestratorError
from orchestrator.events import (
    Event,
    GoalAccepted,
    MissionHalted,
    PolicyConfigured,
    SimulationStarted,
    end_event_types,
    event_payload,
)
from orchestrator.knowledge.world import WorldModel
from orchestrator.mission.context import WORLD_STREAM
from orchestrator.mission.runner import MissionRunner
from orchestrator.mission.simulation import start_simulation
from orchestrator.mission.state import MissionOrder
from orchestrator.planning import Planner
from orchestrator.planning.outcomes import PlanOutcome
from orchestrator.planning.problem import PlanningTask
from orchestrator.planning.tiered import OptimalFirst
from orchestrator.replay.recorded import RecordedPlanner
from orchestrator.replay.verify import comparable
from orchestrator.store import EventStore, Fence, NewEvent, RecordedEvent, StoreStats

_EPS = 1e-9
_ENDS = end_event_types()


class ResumeDiverged(OrchestratorError):
    """The re-run of a mission appended something else than its log holds at `position`."""

    def __init__(self, mission_id: str, position: int | None, message: str) -> None:
        self.mission_id = mission_id
        self.position = position
        super().__init__(
            f"mission {mission_id}: cannot resume, the re-run diverges from the log "
            f"{'at position ' + str(position) if position else 'at its end'}: {message}"
        )


class MissionStore(EventStore):
    """What a worker's runner writes through: fenced appends to `live`, after re-making `journal`.

    While journal records remain, an append must equal the next ones (stream, type,
    sim time, payload without wall-clock fields) and returns their positions without
    writing; `read_stream` and `stream_version` then see the log as it stood before the
    next record (from `start_position` on, before anything was re-made).
    """

    def __init__(
        self,
        live: EventStore,
        fence: Fence | None,
        journal: Sequence[RecordedEvent] = (),
        *,
        mission_id: str = "",
        start_position: int = 0,
    ) -> None:
        self.live = live
        self.fence = fence
        self.mission_id = mission_id
        self.url_for_display = live.url_for_display
        self._journal = list(journal)
        self._next = 0
        self._start_bound = start_position + 1

    @property
    def caught_up(self) -> bool:
        """Whether the journal is used up: appends now go to the log."""
        return self._next >= len(self._journal)

    @property
    def remade(self) -> int:
        """Journal records re-made so far."""
        return self._next

    def _bound(self) -> int | None:
        if self.caught_up:
            return None
        return self._journal[self._next].position if self._next else self._start_bound

    def append(
        self,
        stream_id: str,
        events: Sequence[Event | NewEvent],
        expected_version: int,
        command_id: str | None = None,
        *,
        correlation_id: str | None = None,
        causation_id: int | None = None,
        sim_time: float | None = None,
        fence: Fence | None = None,
    ) -> list[int]:
        if self.caught_up:
            return self.live.append(
                stream_id,
                events,
                expected_version,
                command_id,
                correlation_id=correlation_id,
                causation_id=causation_id,
                sim_time=sim_time,
                fence=fence or self.fence,
            )
        positions = []
        for item in events:
            event, at = (
                (item.event, item.sim_time if item.sim_time is not None else sim_time)
                if isinstance(item, NewEvent)
                else (item, sim_time)
            )
            if self.caught_up:
                raise ResumeDiverged(
                    self.mission_id,
                    None,
                    f"the re-run goes on with {event.event_type} inside a batch the log holds only part of",
                )
            rec = self._journal[self._next]
            self._check(rec, stream_id, event, at)
            positions.append(rec.position)
            self._next += 1
        return positions

    def _check(self, rec: RecordedEvent, stream_id: str, event: Event, at: float | None) -> None:
        if rec.stream_id != stream_id or rec.event_type != event.event_type:
            raise ResumeDiverged(
                self.mission_id,
                rec.position,
                f"the log holds {rec.event_type} on {rec.stream_id}, "
                f"the re-run appended {event.event_type} on {stream_id}",
            )
        if not (at == rec.sim_time or (at is not None and rec.sim_time is not None and abs(at - rec.sim_time) <= _EPS)):
            raise ResumeDiverged(
                self.mission_id,
                rec.position,
                f"{rec.event_type} at sim time {rec.sim_time!r} in the log, {at!r} in the re-run",
            )
        expected, actual = comparable(rec.payload), comparable(event_payload(event))
        if expected != actual:
            fields = sorted(k for k in set(expected) | set(actual) if expected.get(k) != actual.get(k))
            raise ResumeDiverged(self.mission_id, rec.position, f"{rec.event_type} differs in {', '.join(fields)}")

    def read_stream(self, stream_id: str, from_version: int = 1, *, decode: bool = True) -> list[RecordedEvent]:
        records = self.live.read_stream(stream_id, from_version, decode=decode)
        bound = self._bound()
        return records if bound is None else [r for r in records if r.position < bound]

    def stream_version(self, stream_id: str) -> int:
        bound = self._bound()
        if bound is None:
            return self.live.stream_version(stream_id)
        return max(
            (r.stream_version for r in self.live.read_stream(stream_id, decode=False) if r.position < bound), default=0
        )

    def read_all(self, from_position: int = 1, limit: int | None = None, *, decode: bool = True) -> list[RecordedEvent]:
        return self.live.read_all(from_position, limit, decode=decode)

    def last_position(self) -> int:
        return self.live.last_position()

    def stream_ids(self, prefix: str = "") -> list[str]:
        return self.live.stream_ids(prefix)

    def stats(self) -> StoreStats:
        return self.live.stats()

    def wait_for_events(self, after_position: int, timeout: float) -> None:
        self.live.wait_for_events(after_position, timeout)

    def close(self) -> None:
        """The live store belongs to the worker: nothing to close here."""


class RecordedThenLive:
    """The recorded planner outcomes while they last, then the live planner."""

    def __init__(self, recorded: RecordedPlanner, live: Planner) -> None:
        self.recorded = recorded
        self.live = live
        self.name = live.name

    def plan(self, task: PlanningTask, time_limit: float = 60.0, memory_limit_mb: int = 2048) -> PlanOutcome:
        planner = self.recorded if self.recorded.remaining else self.live
        return planner.plan(task, time_limit, memory_limit_mb)


def mission_records(store: EventStore, mission_id: str, robot: str) -> list[RecordedEvent]:
    """A mission's own events, in position order: its stream, and what its runner appended to the
    world and its robot's streams (correlation id = mission id)."""
    own = list(store.read_stream(f"mission-{mission_id}"))
    for stream in (WORLD_STREAM, f"robot-{robot}"):
        own += [r for r in store.read_stream(stream) if r.correlation_id == mission_id]
    return sorted(own, key=lambda r: r.position)


def resume_runner(
    store: EventStore,
    mission_id: str,
    fence: Fence | None,
    *,
    planner: Planner | None = None,
    max_sim_time: float | None = None,
    heartbeat: Callable[[], None] | None = None,
    heartbeat_every: int = 500,
) -> MissionRunner:
    """A runner for `mission_id` re-made up to where its log ends, writing on to `store` (see module docstring).

    `heartbeat` is called every `heartbeat_every` re-made ticks (a worker renews its leases).
    Raises ResumeDiverged, or OrchestratorError for a mission that ended or never started
    its simulation.
    """
    stream = store.read_stream(f"mission-{mission_id}")
    goal = next((r.event for r in stream if isinstance(r.event, GoalAccepted)), None)
    started = next((r for r in stream if isinstance(r.event, SimulationStarted)), None)
    if goal is None or started is None:
        raise OrchestratorError(
            f"mission {mission_id}: no {'GoalAccepted' if goal is None else 'SimulationStarted'} "
            "in its log, nothing to resume"
        )
    if any(r.event_type in _ENDS for r in stream):
        raise OrchestratorError(f"mission {mission_id}: it has ended, nothing to resume")
    policy = next(r.event for r in stream if isinstance(r.event, PolicyConfigured))
    simulation: SimulationStarted = started.event
    journal = [r for r in mission_records(store, mission_id, goal.robot) if r.position > started.position]
    world = WorldModel.from_store(store, simulation.world_position)
    adapter = start_simulation(simulation, world, goal.robot)
    view = MissionStore(store, fence, journal, mission_id=mission_id, start_position=started.position)
    runner = MissionRunner(
        view,
        adapter,
        mission_id=mission_id,
        robot=goal.robot,
        orders=[MissionOrder.from_payload(o) for o in goal.orders],
        policy=policy,
        planner=RecordedThenLive(RecordedPlanner(journal), planner or OptimalFirst()),
        max_sim_time=simulation.max_sim_time if max_sim_time is None else max_sim_time,
        world=world,
        halts=[(r.sim_time or 0.0, r.event) for r in journal if isinstance(r.event, MissionHalted)],
    )
    runner.start(announce=False)
    ticks = 0
    while not view.caught_up:
        if runner.step():
            raise ResumeDiverged(
                mission_id,
                None,
                f"the re-run ended ({runner.ctx.state.outcome}) with "
                f"{len(journal) - view.remade} recorded events not re-made",
            )
        ticks += 1
        if heartbeat is not None and ticks % heartbeat_every == 0:
            heartbeat()
    return runner


__all__ = ["MissionStore", "RecordedThenLive", "ResumeDiverged", "mission_records", "resume_runner"]
