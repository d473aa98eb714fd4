"""A running simulation of a scenario: world, robots, operators, inventory, faults, trace.

`Fleet` owns the scheduler and advances only when asked (`run_until`). Robots
that navigate get a control step every DT on a shared tick aligned to multiples
of DT; robots that wait (loading, docked, idle) cost nothing. A named location takes one
robot (a move to a spot another robot holds waits, phase `held`), and a robot that waits
for nothing steps aside for one it keeps from moving (`sim.stepaside`). Actions are jobs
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

import numpy as np

from orchestrator import fmath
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
from sim.jobs import HELD, Job
from sim.kernel import EventHandle, Scheduler
from sim.operators import Operator
from sim.robot import NavState, Robot, RobotParams
from sim.shapes import Rect
from sim.specs import Scenario
from sim.statecodec import Reader
from sim.stepaside import aside_spot
from sim.trace import TraceWriter
from sim.world import World

DT = 0.1  # control period, seconds
# The fleet's event handlers (names in the scheduler's queue and in snapshots; JOB_TIMER is the actions').
CONTROL_TICK, SAMPLE_POSES, FAULT = "fleet:control_tick", "fleet:sample_poses", "fleet:fault"
# A robot that has made no progress for STEP_ASIDE_AFTER seconds with a standing robot in its way, one
# that has run no action for as long, gets that robot to step aside: to the nearest spot within
# STEP_ASIDE_REACH metres that keeps both radii and STEP_ASIDE_MARGIN off the waiting robot's route.
STEP_ASIDE_AFTER = 5.0
STEP_ASIDE_REACH = 3.0
STEP_ASIDE_MARGIN = 0.15
_STEPS_PER_SECOND = 10  # control ticks between looks for a robot to step aside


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
        self.held: dict[str, Job] = {}  # move_base jobs waiting for another robot to leave their destination
        self.stepping_aside: set[str] = set()  # robots driving off another's route: no job, or a held move
        self.idle_since: dict[str, float] = {}  # when each robot's last job ended (never run: absent)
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
        if robot in self.stepping_aside:
            self.stepping_aside.discard(robot)
            self.robots[robot].cancel_navigation()
        self.idle_since.pop(robot, None)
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
        self.idle_since[job.handle.robot] = self.now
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
        self.control_steps += len(self._moving) + len(self.stepping_aside)
        for name in sorted(self._moving.keys() | self.stepping_aside):
            if name in self.stepping_aside:
                self._step_aside(name, now)
                continue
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
        self._release_spots(now, look=k % _STEPS_PER_SECOND == 0)
        if k % _STEPS_PER_SECOND == 0:
            self._make_way(now)
        if self._tick is None and (self._moving or self.stepping_aside or self.held):
            self._tick = self.sched.schedule((k + 1) * DT, CONTROL_TICK, k + 1)

    def _release_spots(self, now: float, look: bool) -> None:
        """Start each held move whose destination is free, the longest held first (a move is held when it
        starts: by its start, then by name), so no robot waits for ever while others keep taking the spot;
        with `look`, have a robot standing idle on a wanted spot step aside (once per second: the search is
        not free)."""
        for name in sorted(self.held, key=lambda n: (self.held[n].started, n)):
            job = self.held[name]
            destination = job.handle.arg("destination")
            holder = self.spot_holder(destination, name)
            if holder is None:
                del self.held[name]
                job.phase = ""
                if name in self.stepping_aside:
                    self.stepping_aside.discard(name)
                    self.robots[name].cancel_navigation()
                self._drive(job)
            elif look and self._may_step_aside(holder, now):
                spot = self.scenario.locations[destination].pose
                waiting = self.robots[name]
                self._send_aside(holder, name, waiting.pose[:2], (spot.x, spot.y), waiting, now)

    def _step_aside(self, name: str, now: float) -> None:
        """One control step of a robot stepping aside; it stops there, or where it fails."""
        robot = self.robots[name]
        status = robot.control_step(now, DT)
        if status.state is not NavState.RUNNING:
            self.stepping_aside.discard(name)
            x, y, _ = robot.pose
            self.record("stepped_aside", robot=name, x=x, y=y, detail=status.detail)

    def _make_way(self, now: float) -> None:
        """Have each standing robot that waits for nothing and has kept a navigating one from moving
        for STEP_ASIDE_AFTER seconds step off that one's route."""
        for name in sorted(self._moving):
            robot = self.robots[name]
            blocker = robot.blocker
            if blocker is None or blocker[0] != "robot" or robot.stalled_for(now) < STEP_ASIDE_AFTER:
                continue
            if blocker[1] in self.robots and robot.goal is not None and self._may_step_aside(blocker[1], now):
                self._send_aside(blocker[1], name, robot.pose[:2], robot.goal, robot, now)

    def _may_step_aside(self, name: str, now: float) -> bool:
        """Whether `name` stands and waits for nothing it must stay for: no action for STEP_ASIDE_AFTER
        seconds, or a move held that long for its destination. Never docked, never already moving."""
        if name in self._moving or name in self.stepping_aside or self.robots[name].docked:
            return False
        job = self.jobs.get(name)
        if job is not None and not job.result.done:
            return job.phase == HELD and now - job.started >= STEP_ASIDE_AFTER
        return now - self.idle_since.get(name, 0.0) >= STEP_ASIDE_AFTER

    def _send_aside(
        self,
        name: str,
        for_robot: str,
        start: tuple[float, float],
        goal: tuple[float, float],
        waiting: Robot,
        now: float,
    ) -> None:
        """Start `name` driving to a spot off the route of `waiting` from `start` to `goal`, if there is one."""
        standing = self.robots[name]
        spot = self._spot_aside(standing, start, goal, waiting, now)
        if spot is None or fmath.dist(spot, standing.pose[:2]) < standing.params.goal_tolerance:
            return
        if standing.start_navigation(spot, now).state is NavState.RUNNING:
            self.stepping_aside.add(name)
            self.record("step_aside", robot=name, to=list(spot), making_way_for=for_robot)
            self._record_path(name)

    def _spot_aside(
        self, standing: Robot, start: tuple[float, float], goal: tuple[float, float], waiting: Robot, now: float
    ) -> tuple[float, float] | None:
        """Where `standing` goes to clear the route of `waiting` from `start` to `goal` (None: nowhere near)."""
        margin = waiting.radius + waiting.params.planning_margin
        route = self.world.persistent_path(start, goal, margin) or self.world.persistent_path(
            start, goal, waiting.radius
        )
        if route is None:
            return None
        pts = np.asarray(route)
        seg = [
            np.linspace(a, b, max(2, int(fmath.hypot(*(b - a)) / (self.grid.resolution / 2)) + 2))
            for a, b in zip(pts, pts[1:])
        ]
        dense = np.vstack(seg) if seg else pts
        clearance = standing.radius + waiting.radius + STEP_ASIDE_MARGIN
        for inflate in (standing.radius + standing.params.planning_margin, standing.radius):
            grid = self.world.planning_grid(now, inflate, standing.name)
            spot = aside_spot(grid, standing.pose[:2], dense, clearance, STEP_ASIDE_REACH)
            if spot is not None:
                return spot
        return None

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
