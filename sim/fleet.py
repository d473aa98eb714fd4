"""A running simulation of a scenario: world, robots, operators, inventory, faults, trace.

`Fleet` owns the scheduler and advances only when asked (`run_until`). Robots
that navigate get a control step every DT on a shared tick aligned to multiples
of DT; robots that wait (loading, docked, idle) cost nothing. Actions are jobs
started by `begin` and finished by events; `sim.adapter.SimAdapter` wraps this
in the robot action interface. No wall clock is read here.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace

from orchestrator import fmath
from orchestrator.robot import (
    HUMAN_ROBOT_INTERACTION_FAILURES,
    MECHANICAL_ERROR,
    NETWORK_OUTAGE,
    PERCEPTION_FAILURES,
    SOFTWARE_ERROR,
    ActionHandle,
    ActionResult,
    ActionStatus,
)
from sim.faults import Fault
from sim.gridmap import OccupancyGrid
from sim.injector import inject
from sim.inventory import Inventory, InventoryChange
from sim.kernel import EventHandle, Scheduler
from sim.operators import LOAD, UNLOAD, Operator, Outcome, Request
from sim.robot import NavState, Robot, RobotParams
from sim.shapes import Rect
from sim.specs import Scenario
from sim.trace import TraceWriter
from sim.world import World

DT = 0.1  # control period, seconds
UNDOCK_TIME = 2.0
DOCK_TIME = 3.0
DOCK_TOLERANCE = 0.5  # metres from a dock location for `dock` to find the station
AT_LOCATION_TOLERANCE = 0.6  # metres from a location for loading and unloading
BACK_UP = 0.3  # metres reversed by back_up_and_clear
RECOVERY_TIME = {"relocalise": 5.0, "back_up_and_clear": 3.0, "restart_software": 20.0}
RUNNING = ActionResult(ActionStatus.RUNNING)


@dataclass(slots=True, eq=False)
class Job:
    """One started action and how to stop it."""

    handle: ActionHandle
    started: float
    result: ActionResult = RUNNING
    stop: Callable[[], None] | None = field(default=None, repr=False)
    #: What a navigating job does on arrival instead of finishing (dock: dock there).
    on_arrival: Callable[[], None] | None = field(default=None, repr=False)


class Fleet:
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
        self.scenario = scenario
        self.seed = int(seed)
        self.sched = Scheduler(self.seed)
        self.trace = trace
        self.grid = grid if grid is not None else OccupancyGrid.load(scenario.map_file)
        self.world = World(self.grid)
        self.walls = dict(scenario.walls)  # where each movable wall stands now
        for rect in self.walls.values():
            self.world.set_static_rect(rect.x0, rect.y0, rect.x1, rect.y1, True)
        for name, rect in scenario.obstacles.items():
            self.place_obstacle(name, rect)
        for person in scenario.people:
            self.world.add_person(person.name, person.waypoints, person.speed, person.start, person.radius, person.loop)
        self.inventory = Inventory(((i.id, i.type, i.location) for i in scenario.items), scenario.catalogue)
        self.operators = {o.location: Operator(o, self.sched, self.inventory) for o in scenario.operators}
        self.operator_by_name = {o.name: o for o in self.operators.values()}
        base = robot_params or RobotParams()
        self.robots: dict[str, Robot] = {}
        for spec in scenario.robots:
            params = replace(base, **dict(spec.params)) if spec.params else base
            robot = Robot(spec.name, params, (spec.pose.x, spec.pose.y, spec.pose.theta), self.world)
            if spec.docked:
                robot.dock(0.0)
            if spec.battery < 1.0:
                robot.drain(1.0 - spec.battery, 0.0)
            self.robots[spec.name] = robot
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
        for fault in sorted(scenario.faults, key=lambda f: f.at):  # stable: file order among equal times
            self.sched.schedule(fault.at, self.apply_fault, fault)
        if trace is not None:
            self._emit_meta()
            self.sched.schedule(0.0, self._sample_poses)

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
        if job.stop is not None:
            job.stop()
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

    def _after(self, job: Job, delay: float, effect: Callable[[], None] | None = None) -> None:
        """Finish `job` successfully after `delay` seconds, running `effect` first."""

        def done() -> None:
            if job.result.done:
                return
            if effect is not None:
                effect()
            self._finish(job)

        timer = self.sched.schedule_in(delay, done)
        job.stop = lambda: self.sched.cancel(timer)

    def _start_undock(self, job: Job) -> None:
        robot = self.robots[job.handle.robot]
        if not robot.docked:
            self._finish(job, detail="already undocked")
            return
        self._after(job, UNDOCK_TIME, lambda: robot.undock(self.now))

    def _start_dock(self, job: Job) -> None:
        robot = self.robots[job.handle.robot]
        if robot.docked:
            self._finish(job, detail="already docked")
            return
        home = self.home_dock.get(robot.name)
        if home is not None:
            pose = self.scenario.locations[home].pose
            dock: tuple[str, float] | None = (home, fmath.dist(robot.pose[:2], (pose.x, pose.y)))
        else:
            dock = self._nearest(robot, "dock")
        if dock is None:
            self._finish(job, PERCEPTION_FAILURES, "docking station not detected (no dock in the scenario)")
            return
        if dock[1] <= DOCK_TOLERANCE:
            self._after(job, DOCK_TIME, lambda: robot.dock(self.now))
            return
        # Away from the station (Fig. 6 docks right after unloading): drive back to it first.
        pose = self.scenario.locations[dock[0]].pose
        status = robot.start_navigation((pose.x, pose.y), self.now)
        if status.state is NavState.FAILED:
            self._finish(job, status.failure_kind, f"no way back to {dock[0]}: {status.detail}")
            return
        job.on_arrival = lambda: self._after(job, DOCK_TIME, lambda: robot.dock(self.now))
        self._record_path(robot.name)
        job.stop = robot.cancel_navigation
        self._moving[robot.name] = job
        self._ensure_tick()

    def _start_move_base(self, job: Job) -> None:
        name = job.handle.robot
        robot = self.robots[name]
        destination = self.scenario.locations[job.handle.arg("destination")].pose
        if robot.docked:
            self._finish(job, SOFTWARE_ERROR, f"{name} is docked: undock first")
            return
        if robot.battery_at(self.now) <= 0.0:
            self._finish(job, MECHANICAL_ERROR, f"{name}'s battery is empty")
            return
        status = robot.start_navigation((destination.x, destination.y), self.now)
        if status.state is NavState.FAILED:
            self._finish(job, status.failure_kind, status.detail)
            return
        self._record_path(name)
        job.stop = robot.cancel_navigation
        self._moving[name] = job
        self._ensure_tick()

    def _start_wait_until_loading(self, job: Job) -> None:
        self._operator_request(job, LOAD)

    def _start_wait_until_unload(self, job: Job) -> None:
        self._operator_request(job, UNLOAD)

    def _operator_request(self, job: Job, kind: str) -> None:
        h = job.handle
        location = h.arg("l")
        robot = self.robots[h.robot]
        loc = self.scenario.locations[location].pose
        distance = fmath.dist(robot.pose[:2], (loc.x, loc.y))
        if distance > AT_LOCATION_TOLERANCE:
            self._finish(job, SOFTWARE_ERROR, f"{h.robot} is {distance:.2f} m from {location}, not at it")
            return
        operator = self.operators.get(location)
        if operator is None:
            self._finish(job, HUMAN_ROBOT_INTERACTION_FAILURES, f"no operator works at {location}")
            return
        quantity = int(dict(h.args).get("quantity", "1"))

        def done(outcome: Outcome) -> None:
            job.stop = None
            for change in outcome.changes:
                self.record_change(change)
            self._finish(
                job,
                outcome.failure_kind,
                outcome.detail,
                components=list(outcome.components),
                requested=outcome.requested,
                operator=outcome.operator,
            )

        request = Request(kind, h.robot, h.arg("o"), quantity, done)
        job.stop = lambda: operator.withdraw(request)
        operator.submit(request)

    def _start_relocalise(self, job: Job) -> None:
        robot = self.robots[job.handle.robot]
        self._after(job, RECOVERY_TIME["relocalise"], robot.relocalise)

    def _start_back_up_and_clear(self, job: Job) -> None:
        robot = self.robots[job.handle.robot]
        self._after(job, RECOVERY_TIME["back_up_and_clear"], lambda: self._back_up(robot))

    def _start_restart_software(self, job: Job) -> None:
        name = job.handle.robot
        self._after(job, RECOVERY_TIME["restart_software"], lambda: self.software_failed.discard(name))

    def _back_up(self, robot: Robot) -> None:
        """Reverse up to BACK_UP metres along the heading while the footprint stays clear."""
        x, y, theta = robot.pose
        for distance in (BACK_UP, BACK_UP / 2):
            s, c = fmath.sincos(theta)
            bx, by = x - distance * c, y - distance * s
            if self.world.collision(bx, by, robot.radius, self.now, exclude_robot=robot.name) is None:
                robot.teleport((bx, by, theta))
                return

    def location_of(self, robot: str) -> str | None:
        """The named location the robot stands at (within AT_LOCATION_TOLERANCE), or None."""
        nearest = self._nearest(self.robots[robot], None)
        return nearest[0] if nearest is not None and nearest[1] <= AT_LOCATION_TOLERANCE else None

    def _nearest(self, robot: Robot, kind: str | None) -> tuple[str, float] | None:
        best = None
        for loc in self.scenario.locations.values():
            if kind is None or loc.kind == kind:
                d = fmath.dist(robot.pose[:2], (loc.pose.x, loc.pose.y))
                if best is None or d < best[1]:
                    best = (loc.name, d)
        return best

    # -- control loop --------------------------------------------------------------------

    def _ensure_tick(self) -> None:
        if self._tick is None:
            k = math.floor(self.now / DT + 1e-9) + 1
            self._tick = self.sched.schedule(k * DT, self._control_tick, k)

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
                job.stop = None
                if job.on_arrival is not None:
                    self._moving.pop(name, None)
                    arrived, job.on_arrival = job.on_arrival, None
                    arrived()
                else:
                    self._finish(job)
            elif status.state is NavState.FAILED:
                job.stop = None
                self._finish(job, status.failure_kind, status.detail)
            elif robot.path is not path:
                self._record_path(name)
        if self._moving:
            self._tick = self.sched.schedule((k + 1) * DT, self._control_tick, k + 1)

    # -- faults ---------------------------------------------------------------------------

    def apply_fault(self, fault: Fault) -> None:
        """Make a fault happen now (the schedule calls this at `fault.at`; tests may call it directly)."""
        inject(self, fault)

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
        self.sched.schedule_in(self.scenario.pose_period, self._sample_poses)
