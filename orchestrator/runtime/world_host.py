"""The fleet's one simulation behind the log: it acts on the robot commands missions record and reports back.

`WorldHost.step_to(t)` reads the log after the position it has seen, takes up
every command in it at the current sim time (an ActionStarted with an action id
starts the action -- recorded as ActionAccepted --, an ActionFinished with
HALTED_BY_MISSION cancels it), runs the simulator to `t`, and appends what
happened as observation events in one transaction: ActionEnded on the robot's
stream (causation: the command's position), InventoryChanged and injected faults
on the world stream, and robot poses, coalesced: a pose is recorded when the
robot's action was taken up or ended in the step, when it docks, undocks or loses
its localisation, and every `pose_every` sim seconds while it moves or charges -- never once
per control step. Every step's poses go to a `LiveFleet` (memory only) for the
fleet views and the event stream. The host never decides anything for a mission.

Every `snapshot_every` sim seconds (and at `halt`) the step also records a
WorldSnapshot: the simulator's full state and the host's own, from which `resume`
restores a world of any age and re-simulates only what came after it. A step whose
write failed (the database away) keeps its events and writes them first next time,
under the same command id, so nothing the world did is lost or written twice.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

from orchestrator.errors import OrchestratorError, StoreError
from orchestrator.events import (
    ActionAccepted,
    ActionEnded,
    ActionFinished,
    ActionStarted,
    Event,
    InventoryChanged,
    ObservationRecorded,
    WorldSnapshot,
    WorldStarted,
)
from orchestrator.fmath import numeric_stack
from orchestrator.log import get_logger
from orchestrator.robot import SOFTWARE_ERROR, ActionHandle, ActionRejected, ActionStatus, check_action
from orchestrator.runtime.appends import commit
from orchestrator.runtime.bus import command_args
from orchestrator.runtime.world_snapshot import TakeoverPoint, pack, takeover_points, unpack
from orchestrator.store import EventStore, Fence, NewEvent, RecordedEvent
from orchestrator.vocabulary import HALTED_BY_MISSION, SIMULATION_STREAM, WORLD_STREAM, robot_stream
from sim.fleet import Fleet, Job
from sim.gridmap import OccupancyGrid
from sim.specs import Scenario
from sim.trace import TraceWriter

log = get_logger("runtime.world")

#: Trace records the log is told about (the rest -- paths, metadata -- only reach the live views).
_POSE_KEYS = ("x", "y", "theta", "battery", "localised", "docked")


class SnapshotRefused(OrchestratorError):
    """A WorldSnapshot that does not restore (its position and why); the one before it is tried."""


@dataclass(frozen=True, slots=True)
class WorldSettings:
    """How the world host records: pose reports and snapshots (sim seconds)."""

    pose_every: float = 5.0
    snapshot_every: float = 60.0


@dataclass(slots=True)
class RobotView:
    """What the live views show of one robot (memory only, never the log)."""

    robot: str
    x: float
    y: float
    theta: float
    v: float
    battery: float
    docked: bool
    localised: bool
    mode: str = ""
    action: str = ""
    mission: str = ""
    path: list[list[float]] = field(default_factory=list)
    #: What keeps it from going on (`Fleet.waiting_for`): (kind, name, the spot held or None), else None.
    waiting_for: tuple[str, str, str | None] | None = None

    def as_json(self) -> dict[str, Any]:
        """The view as the owner publishes it to other processes and the API shows it (no path)."""
        waiting = self.waiting_for
        return {
            "x": self.x, "y": self.y, "theta": self.theta, "v": self.v, "battery": self.battery,
            "docked": self.docked, "localised": self.localised, "mode": self.mode, "action": self.action,
            "mission": self.mission,
            "waiting_for": None if waiting is None else {"kind": waiting[0], "name": waiting[1], "spot": waiting[2]},
        }  # fmt: skip


class LiveFleet:
    """The newest pose of every robot and the world's sim time, for the views (thread-safe by replacement)."""

    def __init__(self) -> None:
        self.sim_time = 0.0
        self.robots: dict[str, RobotView] = {}
        #: Sim seconds per wall second of the world's owner in this process (0: as fast as it goes).
        self.pace: float | None = None
        self.version = 0
        self.listeners: list[Callable[[LiveFleet], None]] = []

    def publish(self, sim_time: float, robots: dict[str, RobotView]) -> None:
        self.sim_time, self.robots = sim_time, robots
        self.version += 1
        for listener in list(self.listeners):
            listener(self)


@dataclass(slots=True)
class _Running:
    job: Job
    mission_id: str
    action_id: str
    command_position: int


class WorldHost:
    """The simulation of the whole fleet, driven by the log (see module docstring)."""

    def __init__(
        self,
        store: EventStore,
        fleet: Fleet,
        *,
        position: int,
        fence: Fence | None = None,
        settings: WorldSettings | None = None,
        live: LiveFleet | None = None,
    ) -> None:
        if fleet.trace is None:
            raise OrchestratorError("the world host needs a fleet built with a trace (its reports come from it)")
        self.store = store
        self.fleet = fleet
        self.position = position
        self.fence = fence
        self.settings = settings or WorldSettings()
        self.live = live if live is not None else LiveFleet()
        self._running: dict[str, _Running] = {}  # action id -> job
        self._by_handle: dict[int, str] = {}  # fleet handle id -> action id
        self._next_handle = 1
        self._trace_seen = len(fleet.trace.records)
        self._last_pose: dict[str, tuple[float, bool, bool]] = {}
        self._touched: set[str] = set()
        self._paths: dict[str, list[list[float]]] = {}
        #: Whether this host took over a world the log already had (`resume`), not a fresh one.
        self.resumed = False
        self._snapshot_at = fleet.now
        self._unwritten: list[tuple[str, Event, float, int | None]] = []
        self._commits = 0  # this host's writes, for their command ids
        self._host_id = f"world:{position}"
        self._scenario_source = fleet.scenario.name  # what a snapshot says loads the scenario again
        self._seed = 0

    @classmethod
    def start(
        cls,
        store: EventStore,
        scenario: Scenario,
        seed: int,
        *,
        pace: float,
        source: str | None = None,
        host: str = "",
        fence: Fence | None = None,
        settings: WorldSettings | None = None,
        live: LiveFleet | None = None,
        grid: OccupancyGrid | None = None,
    ) -> WorldHost:
        """A fresh simulation of `scenario`, recorded as WorldStarted and every robot's first pose.

        `source` is what loads the scenario again (a shipped name or a file path; default its name);
        `grid` the map of a generated scenario (default: the scenario's map file).
        """
        fleet = Fleet(scenario, seed, trace=TraceWriter(), grid=grid)
        started = WorldStarted(source or scenario.name, int(seed), float(pace), numeric_stack(), host)
        world = cls(store, fleet, position=store.last_position(), fence=fence, settings=settings, live=live)
        world._scenario_source, world._seed = started.scenario, started.seed
        events: list[tuple[str, Event]] = [(SIMULATION_STREAM, started)]
        events += [(robot_stream(name), world._pose_event(name)) for name in sorted(fleet.robots)]
        world._commit(events, fleet.now)
        world._publish()
        return world

    @classmethod
    def resume(
        cls,
        store: EventStore,
        scenario: Scenario,
        *,
        pace: float,
        source: str | None = None,
        host: str = "",
        fence: Fence | None = None,
        settings: WorldSettings | None = None,
        live: LiveFleet | None = None,
        grid: OccupancyGrid | None = None,
    ) -> WorldHost:
        """Take over the world the log records: re-create the simulation where the log ends, then go on.

        The simulation is restored from the latest WorldSnapshot that restores (one that
        does not is logged, `world.snapshot_refused`, and the one before it tried; if the
        world has none, it is started again from its WorldStarted) and re-run through the commands
        the log holds after it, each taken up at the sim time the world recorded taking
        it up (ActionAccepted, and the halts it recorded); since the simulator is
        deterministic that gives back the exact state the previous owner had, and its
        reports are not written again. Then a WorldStarted with `restored_from` (the
        position restored from) records the new owner, and the world goes on. Raises
        OrchestratorError when the log holds no world of this scenario.
        """
        refused: list[str] = []
        for point in takeover_points(store):
            if point.scenario not in (scenario.name, source):
                raise OrchestratorError(
                    f"the log's world is scenario {point.scenario!r}, this worker is configured for "
                    f"{source or scenario.name!r}"
                )
            try:
                world = cls._restored(store, scenario, point, fence, settings, live, grid)
            except SnapshotRefused as exc:
                # A snapshot this code cannot restore (damaged, or a bug of the code that wrote it): the one
                # before it, re-run through the commands since, gives the same world, only later.
                log.warning("world.snapshot_refused", position=point.record.position, error=str(exc))
                refused.append(str(exc))
                continue
            break
        else:
            if refused:
                raise OrchestratorError(f"no snapshot of the log's world restores: {refused[-1]}")
            raise OrchestratorError(f"{store.url_for_display}: the log holds no world to take over")
        origin, after = point.record, world.position
        world.resumed = True
        world._scenario_source, world._seed = point.scenario, point.seed
        pending = world._replay(store.read_all(after + 1), after, applied_from=origin.position)
        world._snapshot_at = origin.sim_time or 0.0
        event = WorldStarted(point.scenario, point.seed, float(pace), numeric_stack(), host, origin.position)
        world._host_id = f"world:{world.position}"
        world._commit([(SIMULATION_STREAM, event)], world.fleet.now)
        taken_up: list = []  # commands the last owner never took up: this owner's, once it has recorded itself
        for position, command in pending:
            world._start(command, position, taken_up)
        if taken_up:
            world._commit_timed(taken_up)
        world._publish()
        return world

    @classmethod
    def _restored(
        cls,
        store: EventStore,
        scenario: Scenario,
        point: TakeoverPoint,
        fence: Fence | None,
        settings: WorldSettings | None,
        live: LiveFleet | None,
        grid: OccupancyGrid | None,
    ) -> WorldHost:
        """The world as `point` holds it, its `position` what it has taken in of the log; SnapshotRefused
        for a snapshot that does not restore."""
        origin, snapshot = point.record, point.snapshot
        if snapshot is None:
            fleet = Fleet(scenario, point.seed, trace=TraceWriter(), grid=grid)
            return cls(store, fleet, position=origin.position, fence=fence, settings=settings, live=live)
        where = f"the WorldSnapshot at position {origin.position}"
        try:
            state = unpack(snapshot.state, f"{store.url_for_display} position {origin.position}")
            fleet = Fleet.restore(scenario, state["fleet"], grid=grid, trace=TraceWriter())
            world = cls(store, fleet, position=snapshot.through, fence=fence, settings=settings, live=live)
            world._load_host_state(state["host"], where)
        except StoreError:
            raise
        except OrchestratorError as exc:
            raise SnapshotRefused(f"{where}: {str(exc).removeprefix(where + ': ')}") from None
        return world

    def _replay(
        self, records: Sequence[RecordedEvent], after: int, *, applied_from: int
    ) -> list[tuple[int, ActionStarted]]:
        """Re-run the simulation through the log's commands after position `after` (see `resume`), writing
        nothing; what the world recorded before `applied_from` (its snapshot) is in the restored state.
        Returns the commands nobody took up yet (the last owner stopped between a mission's write and its
        next step), with their positions, in log order."""
        commands: dict[str, tuple[ActionStarted, int]] = {}
        answered: set[str] = set()  # commands the world took up or refused, or the mission ended
        last_time = self.fleet.now
        for r in records:
            if r.position <= after:
                continue
            event = r.event
            if isinstance(event, ActionAccepted | ActionEnded | ActionFinished) and event.action_id:
                answered.add(event.action_id)
            if isinstance(event, ActionStarted) and event.action_id:
                commands[event.action_id] = (event, r.position)
            elif r.position <= applied_from:
                pass
            elif isinstance(event, ActionAccepted) and event.action_id in commands:
                self.fleet.run_until(max(self.fleet.now, r.sim_time or 0.0))
                command, position = commands[event.action_id]
                self._start(command, position, [])
            elif isinstance(event, ActionEnded) and event.status == ActionStatus.HALTED.value:
                running = self._running.get(event.action_id)
                if running is not None and not running.job.result.done and r.sim_time is not None:
                    self.fleet.run_until(max(self.fleet.now, r.sim_time))
                    self.fleet.halt(running.job)
            elif isinstance(event, ObservationRecorded) and event.kind == "pose" and r.stream_id.startswith("robot-"):
                data = event.data  # when the next pose report is due goes on from the last one recorded
                self._last_pose[str(data["robot"])] = (r.sim_time or 0.0, bool(data["docked"]), bool(data["localised"]))
            if r.stream_id.startswith("robot-") or r.stream_id in (WORLD_STREAM, SIMULATION_STREAM):
                last_time = max(last_time, r.sim_time or 0.0)
            self.position = r.position
        self.fleet.run_until(max(self.fleet.now, last_time))
        self._observe([])  # what the re-run reported is in the log already
        return sorted(
            ((position, command) for action_id, (command, position) in commands.items() if action_id not in answered),
            key=lambda pending: pending[0],
        )

    @property
    def now(self) -> float:
        return self.fleet.now

    def catch_up_to(self, t: float) -> None:
        """Run the simulation on to `t` with no new command (the next step records what happened)."""
        if t > self.fleet.now:
            self.fleet.run_until(t)

    # -- one step ----------------------------------------------------------------------

    def step_to(self, t: float, records: Iterable[RecordedEvent] | None = None) -> None:
        """Take up the commands in the log after `position` (`records`, when the caller has read
        them; else the store is read), run the simulation to `t`, and record what happened."""
        events, self._unwritten = self._unwritten, []  # a step whose write failed is written first
        self._touched = set()
        for record in self.store.read_all(self.position + 1) if records is None else records:
            if record.position <= self.position:
                continue
            self.position = record.position
            self._command(record.event, record.position, events)
        if t > self.fleet.now:
            self.fleet.run_until(t)
        self._observe(events)
        self._poses(events)
        if self.fleet.now - self._snapshot_at >= self.settings.snapshot_every - 1e-9:
            events.append((SIMULATION_STREAM, self._snapshot_event(), self.fleet.now, None))
        self._commit_timed(events)
        self._publish()

    def halt(self) -> None:
        """Record a WorldSnapshot now (an owner stopping in good order), so the next owner re-runs nothing."""
        events, self._unwritten = self._unwritten, []
        self._observe(events)
        events.append((SIMULATION_STREAM, self._snapshot_event(), self.fleet.now, None))
        self._commit_timed(events)

    def _snapshot_event(self) -> WorldSnapshot:
        self._snapshot_at = self.fleet.now
        state = {"fleet": self.fleet.snapshot(), "host": self._host_state()}
        return WorldSnapshot(self._scenario_source, self._seed, self.position, pack(state))

    def _host_state(self) -> dict:
        """What the host keeps beside the simulator: which job answers which mission's action."""
        running = [
            [action_id, r.mission_id, r.job.handle.id, r.command_position]
            for action_id, r in sorted(self._running.items())
        ]
        last_pose = {name: [t, docked, localised] for name, (t, docked, localised) in sorted(self._last_pose.items())}
        return {"running": running, "next_handle": self._next_handle, "last_pose": last_pose}

    def _load_host_state(self, state: dict, where: str) -> None:
        jobs = {job.handle.id: job for job in self.fleet.jobs.values()}
        try:
            for action_id, mission_id, handle_id, command_position in state["running"]:
                job = jobs.get(int(handle_id))
                if job is None:
                    raise OrchestratorError(
                        f"{where}: action {action_id!r} names fleet job {handle_id}, which it lacks"
                    )
                self._running[str(action_id)] = _Running(job, str(mission_id), str(action_id), int(command_position))
                self._by_handle[int(handle_id)] = str(action_id)
            self._next_handle = int(state["next_handle"])
            self._last_pose = {
                str(name): (float(t), bool(docked), bool(localised))
                for name, (t, docked, localised) in state["last_pose"].items()
            }
        except (KeyError, TypeError, ValueError) as exc:
            raise OrchestratorError(f"{where}: the host's part of the snapshot is malformed ({exc!r})") from None

    def _command(self, event: Event | None, position: int, out: list) -> None:
        if isinstance(event, ActionStarted) and event.action_id:
            self._start(event, position, out)
        elif (
            isinstance(event, ActionFinished)
            and event.action_id
            and event.status == ActionStatus.HALTED.value
            and event.detail == HALTED_BY_MISSION
        ):
            running = self._running.get(event.action_id)
            if running is not None and not running.job.result.done:
                self.fleet.halt(running.job)  # its end comes back through the trace, as HALTED

    def _start(self, event: ActionStarted, position: int, out: list) -> None:
        now = self.fleet.now
        stream = robot_stream(event.robot)
        try:
            if event.robot not in self.fleet.robots:
                raise ActionRejected(
                    f"no robot {event.robot!r} in this world (it has: {', '.join(sorted(self.fleet.robots))})"
                )
            ordered = check_action(event.action, command_args(event.action, tuple(event.args)))
            for port, value in ordered:
                if port in ("destination", "l") and value not in self.fleet.scenario.locations:
                    raise ActionRejected(f"{event.action}: no location {value!r} in this world")
        except ActionRejected as exc:
            ended = ActionEnded(event.robot, event.mission_id, event.action_id, "FAILURE", SOFTWARE_ERROR, str(exc))
            out.append((stream, ended, now, position))
            return
        handle = ActionHandle(self._next_handle, event.robot, event.action, ordered)
        self._next_handle += 1
        self._by_handle[handle.id] = event.action_id
        out.append((stream, ActionAccepted(event.robot, event.mission_id, event.action_id), now, position))
        self._touched.add(event.robot)
        job = self.fleet.begin(handle)
        self._running[event.action_id] = _Running(job, event.mission_id, event.action_id, position)

    def _observe(self, out: list) -> None:
        trace = self.fleet.trace
        assert trace is not None
        new = trace.records[self._trace_seen :]
        trace.records.clear()  # a daemon runs for days: the trace is read once, then dropped
        self._trace_seen = 0
        for record in new:
            data = record.data
            if record.kind == "action_finished":
                action_id = self._by_handle.pop(int(data["handle"]), None)
                if action_id is None:
                    continue
                running = self._running.pop(action_id)
                extra = {
                    k: v
                    for k, v in data.items()
                    if k not in ("robot", "action", "args", "handle", "status", "failure_kind", "detail", "duration")
                }
                ended = ActionEnded(
                    data["robot"],
                    running.mission_id,
                    action_id,
                    str(data["status"]),
                    data.get("failure_kind"),
                    str(data.get("detail", "")),
                    _json(extra),
                )
                out.append((robot_stream(data["robot"]), ended, record.t, running.command_position))
                self._touched.add(data["robot"])
            elif record.kind == "inventory":
                change = InventoryChanged(
                    component=data["component"],
                    component_type=data["type"],
                    location=data.get("location"),
                    previous_location=data.get("previous"),
                )
                out.append((WORLD_STREAM, change, record.t, None))
            elif record.kind == "fault":
                out.append((WORLD_STREAM, ObservationRecorded("sim", "fault", _json(dict(data))), record.t, None))
            elif record.kind == "path":
                self._paths[data["robot"]] = [list(p) for p in data["points"]]

    def _poses(self, out: list) -> None:
        now = self.fleet.now
        for name in sorted(self.fleet.robots):
            robot = self.fleet.robots[name]
            last = self._last_pose.get(name)
            flags = (robot.docked, robot.localised)
            due = (
                name in self._touched
                or last is None
                or flags != last[1:]
                or (robot.v != 0.0 and now - last[0] >= self.settings.pose_every - 1e-9)
                or (robot.docked and now - last[0] >= self.settings.pose_every - 1e-9 and _charging(robot, now))
            )
            if due:
                out.append((robot_stream(name), self._pose_event(name), now, None))

    def _pose_event(self, name: str) -> ObservationRecorded:
        robot = self.fleet.robots[name]
        x, y, theta = robot.pose
        now = self.fleet.now
        self._last_pose[name] = (now, robot.docked, robot.localised)
        data = {"robot": name, "x": x, "y": y, "theta": theta, "battery": robot.battery_level(now),
                "localised": robot.localised, "docked": robot.docked}  # fmt: skip
        return ObservationRecorded("sim", "pose", data)

    # -- writing ------------------------------------------------------------------------

    def _commit(self, events: list[tuple[str, Event]], at: float) -> None:
        self._commit_timed([(stream, event, at, None) for stream, event in events])

    def _commit_timed(self, events: list[tuple[str, Event, float, int | None]]) -> None:
        if not events:
            return
        batches: dict[str, list[NewEvent]] = {}
        for stream, event, at, cause in events:
            batches.setdefault(stream, []).append(NewEvent(event, sim_time=at, causation_id=cause))
        self._unwritten = events
        # One command id a write: retried after a lost answer, it is not written twice.
        commit(
            self.store,
            batches,
            fence=self.fence,
            correlation_id=None,
            command_id=f"{self._host_id}:{self._commits + 1}",
        )
        self._unwritten = []
        self._commits += 1

    def _publish(self) -> None:
        fleet = self.fleet
        views: dict[str, RobotView] = {}
        for name in sorted(fleet.robots):
            robot = fleet.robots[name]
            x, y, theta = robot.pose
            job = fleet.jobs.get(name)
            running = job is not None and not job.result.done
            mission = ""
            if running and job is not None:
                action_id = self._by_handle.get(job.handle.id, "")
                mission = self._running[action_id].mission_id if action_id in self._running else ""
            views[name] = RobotView(
                name,
                x,
                y,
                theta,
                robot.v,
                robot.battery_level(fleet.now),
                robot.docked,
                robot.localised,
                robot.mode,
                job.handle.action if running and job is not None else "",
                mission,
                self._paths.get(name, []) if robot.navigating else [],
                fleet.waiting_for(name),
            )
        self.live.publish(fleet.now, views)


def _json(value: Any) -> Any:
    """A trace record's values as plain JSON (tuples to lists)."""
    if isinstance(value, dict):
        return {str(k): _json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json(v) for v in value]
    return value


__all__ = ["LiveFleet", "RobotView", "SnapshotRefused", "WorldHost", "WorldSettings"]


def _charging(robot, now: float) -> bool:
    """Docked and not yet full: its battery is reported as it charges (a recharge waits on it)."""
    return robot.battery_level(now) < 1.0
