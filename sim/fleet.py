"""A running simulation of a scenario: world, robots, operators, inventory, faults, trace.

`Fleet` owns the scheduler and advances only when asked (`run_until`). Robots
that navigate get a control step every DT on a shared tick aligned to multiples
of DT; robots that wait (loading, docked, idle) cost nothing. Actions are jobs
(`sim.jobs`) started by `begin` and finished by events; `sim.adapter.SimAdapter`
wraps this in the robot action interface. Every pending event is data dispatched
to a handler registered by its owner, so `snapshot()` writes the whole simulation
out and `Fleet.restore` continues it bit for bit. No wall clock is read here.
"""

from __future__ import annotations

import copy
import math
from dataclasses import replace
from typing import Any

from orchestrator.robot import (
    NETWORK_OUTAGE,
    SOFTWARE_ERROR,
    ActionHandle,
    ActionResult,
    ActionStatus,
)
from sim import snapshot as envelope
from sim.actions import DOCK_TIME, JOB_TIMER, FleetActions
from sim.faults import Fault
from sim.gridmap import OccupancyGrid
from sim.injector import inject
from sim.inventory import Inventory, InventoryChange
from sim.jobs import Job
from sim.kernel import EventHandle, Scheduler
from sim.operators import Operator
from sim.robot import NavState, Robot, RobotParams
from sim.shapes import Rect
from sim.specs import Scenario
from sim.statecodec import Reader
from sim.trace import TraceWriter
from sim.world import World

DT = 0.1  # control period, seconds
# The fleet's event handlers (names in the scheduler's queue and in snapshots; JOB_TIMER is the actions').
CONTROL_TICK, SAMPLE_POSES, FAULT = "fleet:control_tick", "fleet:sample_poses", "fleet:fault"


class Fleet(FleetActions):
    """The simulated lab or warehouse: call `begin`/`halt` for actions and `run_until` to advance."""

    def __init__(
        self,
        scenario: Scenario,
        seed: int,
        *,
        trace: TraceWriter | None = None,
        grid: OccupancyGrid | None = None,
        robot_params: RobotParams | None = None,
    ) -> None:
        self._build(scenario, seed, trace, grid, robot_params)
        for rect in self.walls.values():
            self.world.set_static_rect(rect.x0, rect.y0, rect.x1, rect.y1, True)
        for name, rect in scenario.obstacles.items():
            self.place_obstacle(name, rect)
        for spec in scenario.robots:
            robot = self.robots[spec.name]
            if spec.docked:
                robot.dock(0.0)
            if spec.battery < 1.0:
                robot.drain(1.0 - spec.battery, 0.0)
        for fault in sorted(scenario.faults, key=lambda f: f.at):  # stable: file order among equal times
            self.sched.schedule(fault.at, FAULT, fault.as_data())
        if trace is not None:
            self._emit_meta()
            self.sched.schedule(0.0, SAMPLE_POSES)

    def _build(
        self,
        scenario: Scenario,
        seed: int,
        trace: TraceWriter | None,
        grid: OccupancyGrid | None,
        robot_params: RobotParams | None,
    ) -> None:
        """Everything a fresh and a restored fleet share: the parts, in their initial state."""
        self.scenario = scenario
        self.seed = int(seed)
        self.sched = Scheduler(self.seed)
        self.trace = trace
        self.grid = grid if grid is not None else OccupancyGrid.load(scenario.map_file)
        self.world = World(self.grid)
        self.walls = dict(scenario.walls)  # where each movable wall stands now
        for person in scenario.people:
            self.world.add_person(person.name, person.waypoints, person.speed, person.start, person.radius, person.loop)
        self.inventory = Inventory(((i.id, i.type, i.location) for i in scenario.items), scenario.catalogue)
        self.operators = {
            o.location: Operator(o, self.sched, self.inventory, self._operator_done) for o in scenario.operators
        }
        self.operator_by_name = {o.name: o for o in self.operators.values()}
        self.robot_params = base = robot_params or RobotParams()
        self.robots: dict[str, Robot] = {}
        for spec in scenario.robots:
            params = replace(base, **dict(spec.params)) if spec.params else base
            self.robots[spec.name] = Robot(spec.name, params, (spec.pose.x, spec.pose.y, spec.pose.theta), self.world)
        #: Each robot's own dock: where it starts, when that is a dock (`dock` goes back there).
        self.home_dock = {
            spec.name: spec.start
            for spec in scenario.robots
            if spec.start in scenario.locations and scenario.locations[spec.start].kind == "dock"
        }
        self.jobs: dict[str, Job] = {}  # the running job of each robot
        self.network_down_until: dict[str, float] = {}
        self.software_failed: set[str] = set()
        self._moving: dict[str, Job] = {}
        self.control_steps = 0  # robot control steps run so far (waiting robots add none)
        self._tick: EventHandle | None = None
        self._last_pose: dict[str, tuple] = {}
        self._identity_cache: dict[str, Any] | None = None
        for name, handler in (
            (CONTROL_TICK, self._control_tick),
            (SAMPLE_POSES, self._sample_poses),
            (FAULT, self._scheduled_fault),
            (JOB_TIMER, self._job_timer),
        ):
            self.sched.register(name, handler)

    # -- snapshots ------------------------------------------------------------------------

    def snapshot(self) -> dict[str, Any]:
        """The whole simulation as JSON data (`sim.snapshot`); `Fleet.restore` continues it exactly.

        Take it between calls, not from inside an event. People and the map are not in
        it: they come from the scenario (and grid) given to `restore`.
        """
        return envelope.take(self)

    @classmethod
    def restore(
        cls,
        scenario: Scenario,
        snapshot: dict[str, Any],
        *,
        grid: OccupancyGrid | None = None,
        trace: TraceWriter | None = None,
    ) -> Fleet:
        """The fleet a `snapshot()` was taken of, continuing from that instant.

        `scenario` (and `grid`, for a generated map) must be the ones the snapshot's fleet
        ran. `trace` receives the records from here on (no `meta` record: the run goes on);
        poses are sampled on if the snapshotted fleet sampled them. SnapshotError names
        what is wrong: another schema, a changed digest, another scenario or map, a
        missing or malformed field.
        """
        return envelope.restore(cls, scenario, snapshot, grid=grid, trace=trace)

    def _identity(self) -> dict[str, Any]:
        """What a snapshot checks the scenario and map by (computed once)."""
        if self._identity_cache is None:
            self._identity_cache = envelope.identity(self.scenario, self.grid)
        return copy.deepcopy(self._identity_cache)

    # -- clock -------------------------------------------------------------------------

    @property
    def now(self) -> float:
        return self.sched.now

    def run_until(self, t: float) -> float:
        self.sched.run_until(t)
        return self.sched.now

    # -- actions -------------------------------------------------------------------------

    def begin(self, handle: ActionHandle) -> Job:
        """Start an action job for its robot, preempting a running one."""
        robot = handle.robot
        previous = self.jobs.get(robot)
        if previous is not None and not previous.result.done:
            self._finish(previous, None, f"preempted by {handle.action} (handle {handle.id})", halted=True)
        job = Job(handle, self.now)
        self.jobs[robot] = job
        self.record("action_started", robot=robot, action=handle.action, args=list(handle.arg_values), handle=handle.id)
        if self.network_down(robot):
            self._finish(job, NETWORK_OUTAGE, f"no link to {robot} until t={self.network_down_until[robot]:g}")
        elif robot in self.software_failed and handle.action != "restart_software":
            self._finish(job, SOFTWARE_ERROR, f"{robot}'s software has crashed: restart it")
        else:
            getattr(self, f"_start_{handle.action}")(job)
        return job

    def halt(self, job: Job) -> None:
        """Stop a running job; it then reads HALTED. Finished jobs stay as they are."""
        if not job.result.done:
            self._finish(job, None, f"halted at t={self.now:g}", halted=True)

    def network_down(self, robot: str) -> bool:
        return self.now < self.network_down_until.get(robot, -math.inf)

    def _finish(
        self, job: Job, failure_kind: str | None = None, detail: str = "", *, halted: bool = False, **data
    ) -> None:
        if job.result.done:
            return
        if job.phase:
            self._stop(job)
        if halted:
            status = ActionStatus.HALTED
        else:
            status = ActionStatus.SUCCESS if failure_kind is None else ActionStatus.FAILURE
        job.result = ActionResult(status, failure_kind, detail, data)
        self._moving.pop(job.handle.robot, None)
        h = job.handle
        self.record(
            "action_finished",
            robot=h.robot,
            action=h.action,
            args=list(h.arg_values),
            handle=h.id,
            status=status.value,
            failure_kind=failure_kind,
            detail=detail,
            duration=self.now - job.started,
            **data,
        )

    # -- control loop --------------------------------------------------------------------

    def _ensure_tick(self) -> None:
        if self._tick is None:
            k = math.floor(self.now / DT + 1e-9) + 1
            self._tick = self.sched.schedule(k * DT, CONTROL_TICK, k)

    def _control_tick(self, k: int) -> None:
        self._tick = None
        now = self.now
        self.control_steps += len(self._moving)
        for name in sorted(self._moving):
            job = self._moving.get(name)
            if job is None:  # ended by something earlier in this tick
                continue
            robot = self.robots[name]
            path = robot.path
            status = robot.control_step(now, DT)
            if status.state is NavState.ARRIVED:
                job.phase = ""
                if job.then == "dock":
                    self._moving.pop(name, None)
                    self._after(job, DOCK_TIME, "dock")
                else:
                    self._finish(job)
            elif status.state is NavState.FAILED:
                job.phase = ""
                self._finish(job, status.failure_kind, status.detail)
            elif robot.path is not path:
                self._record_path(name)
        if self._moving:
            self._tick = self.sched.schedule((k + 1) * DT, CONTROL_TICK, k + 1)

    # -- faults ---------------------------------------------------------------------------

    def apply_fault(self, fault: Fault) -> None:
        """Make a fault happen now (the schedule calls this at `fault.at`; tests may call it directly)."""
        inject(self, fault)

    def _scheduled_fault(self, data: dict[str, Any]) -> None:
        self.apply_fault(Fault.from_data(Reader(data)))

    def place_obstacle(self, name: str, r: Rect) -> None:
        """Put a movable box covering rectangle r into the world."""
        self.world.add_movable(name, (r.x0 + r.x1) / 2, (r.y0 + r.y1) / 2, (r.x1 - r.x0, r.y1 - r.y0))

    def fail_running(self, robot: str, kind: str, detail: str) -> None:
        """End the robot's running action, if any, with a failure."""
        job = self.jobs.get(robot)
        if job is not None and not job.result.done:
            self._finish(job, kind, detail)

    # -- trace ---------------------------------------------------------------------------------

    def record(self, kind: str, **data) -> None:
        """Add a trace record at the current sim time (nothing when the fleet has no trace)."""
        if self.trace is not None:
            self.trace.emit(self.now, kind, **data)

    def record_change(self, change: InventoryChange) -> None:
        self.record(
            "inventory",
            component=change.component,
            type=change.component_type,
            location=change.location,
            previous=change.previous,
        )

    def _record_path(self, robot: str) -> None:
        path = self.robots[robot].path
        if self.trace is not None and path is not None:
            step = max(1, len(path.x) // 200)  # a plot needs the shape, not every sample
            xs, ys = path.x[::step].tolist(), path.y[::step].tolist()
            xs.append(float(path.x[-1]))
            ys.append(float(path.y[-1]))
            self.record("path", robot=robot, points=[[x, y] for x, y in zip(xs, ys)])

    def _emit_meta(self) -> None:
        s = self.scenario
        self.record(
            "meta",
            scenario=s.name,
            seed=self.seed,
            map=str(s.map_file),
            dt=DT,
            locations={n: [loc.pose.x, loc.pose.y, loc.pose.theta] for n, loc in s.locations.items()},
            robots=[r.name for r in s.robots],
            walls={n: r.as_list() for n, r in s.walls.items()},
            corridors={n: r.as_list() for n, r in s.corridors.items()},
            inventory=self.inventory.counts(),
        )

    def _sample_poses(self) -> None:
        for name in sorted(self.robots):
            robot = self.robots[name]
            x, y, theta = robot.pose
            battery = robot.battery_at(self.now)
            state = (round(x, 3), round(y, 3), round(theta, 3), round(battery, 3), robot.localised, robot.docked)
            if self._last_pose.get(name) != state:
                self._last_pose[name] = state
                self.record(
                    "pose",
                    robot=name,
                    x=x,
                    y=y,
                    theta=theta,
                    battery=battery,
                    localised=robot.localised,
                    docked=robot.docked,
                )
        self.sched.schedule_in(self.scenario.pose_period, SAMPLE_POSES)
