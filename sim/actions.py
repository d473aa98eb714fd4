"""The robot actions of the PDDL domain as fleet jobs: how each starts, what it waits for, how it ends.

`FleetActions` is the part of `sim.fleet.Fleet` that knows the actions: `_start_<action>`
puts a job (`sim.jobs`) into its phase (a named timer, a navigation, an operator request)
and the handlers here end it (`_job_timer`, `_operator_done`; arrival is the control
loop's). No closures: what happens next is data on the job. It holds no state of its own:
the attributes it uses (robots, scheduler, operators, jobs, ...) are the fleet's.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from orchestrator import fmath
from orchestrator.robot import (
    HUMAN_ROBOT_INTERACTION_FAILURES,
    LOW_BATTERY,
    PERCEPTION_FAILURES,
    SOFTWARE_ERROR,
)
from sim.jobs import HELD, NAVIGATE, OPERATOR, TIMER, Job
from sim.operators import LOAD, UNLOAD, Outcome, Request
from sim.robot import NavState, Robot

if TYPE_CHECKING:
    from sim.fleet import Fleet

UNDOCK_TIME = 2.0
DOCK_TIME = 3.0
DOCK_TOLERANCE = 0.5  # metres from a dock location for `dock` to find the station
AT_LOCATION_TOLERANCE = 0.6  # metres from a location for loading and unloading
BACK_UP = 0.3  # metres reversed by back_up_and_clear
RECOVERY_TIME = {"relocalise": 5.0, "back_up_and_clear": 3.0, "restart_software": 20.0}
JOB_TIMER = "fleet:job_timer"  # the event that ends a job in phase TIMER


class FleetActions:
    """The actions' part of Fleet (a mixin: every attribute it reads is the fleet's)."""

    def _stop(self: Fleet, job: Job) -> None:
        """Undo what the job waits for: its timer, the navigation, the operator request."""
        phase, job.phase = job.phase, ""
        if phase == TIMER:
            self.sched.cancel(job.timer)
            job.timer = None
        elif phase == NAVIGATE:
            self.robots[job.handle.robot].cancel_navigation()
        elif phase == OPERATOR:
            self.operators[job.handle.arg("l")].withdraw(job.handle.robot, job.handle.id)
        elif phase == HELD:
            self.held.pop(job.handle.robot, None)

    def _after(self: Fleet, job: Job, delay: float, effect: str | None = None) -> None:
        """Finish `job` successfully after `delay` seconds, applying `effect` (see sim.jobs) first."""
        job.phase, job.then = TIMER, effect
        job.timer = self.sched.schedule_in(delay, JOB_TIMER, job.handle.robot, job.handle.id)

    def _job_timer(self: Fleet, robot: str, handle_id: int) -> None:
        job = self.jobs.get(robot)
        if job is None or job.handle.id != handle_id or job.phase != TIMER:  # stopping a job cancels its timer
            raise AssertionError(f"a timer of {robot}'s job {handle_id} ran, but that job no longer waits for it")
        job.phase, job.timer = "", None
        if job.then is not None:
            self._apply_effect(self.robots[robot], job.then)
        self._finish(job)

    def _apply_effect(self: Fleet, robot: Robot, effect: str) -> None:
        if effect == "undock":
            robot.undock(self.now)
        elif effect == "dock":
            robot.dock(self.now)
        elif effect == "relocalise":
            robot.relocalise()
        elif effect == "back_up":
            self._back_up(robot)
        elif effect == "restart_software":
            self.software_failed.discard(robot.name)
        else:  # Job.from_state admits only sim.jobs.EFFECTS
            raise AssertionError(f"unknown job effect {effect!r}")

    def _start_undock(self: Fleet, job: Job) -> None:
        robot = self.robots[job.handle.robot]
        if not robot.docked:
            self._finish(job, detail="already undocked")
            return
        self._after(job, UNDOCK_TIME, "undock")

    def _start_dock(self: Fleet, job: Job) -> None:
        robot = self.robots[job.handle.robot]
        if robot.docked:
            self._finish(job, detail="already docked")
            return
        home = self.home_dock.get(robot.name)
        if home is not None:
            at = self.scenario.locations[home].pose
            dock: tuple[str, float] | None = (home, fmath.dist(robot.pose[:2], (at.x, at.y)))
        else:
            dock = self._nearest(robot, "dock")
        if dock is None:
            self._finish(job, PERCEPTION_FAILURES, "docking station not detected (no dock in the scenario)")
            return
        if dock[1] <= DOCK_TOLERANCE:
            self._after(job, DOCK_TIME, "dock")
            return
        # Away from the station (Fig. 6 docks right after unloading): drive back to it first.
        pose = self.scenario.locations[dock[0]].pose
        status = robot.start_navigation((pose.x, pose.y), self.now)
        if status.state is NavState.FAILED:
            self._finish(job, status.failure_kind, f"no way back to {dock[0]}: {status.detail}")
            return
        self._record_path(robot.name)
        job.phase, job.then = NAVIGATE, "dock"
        self._moving[robot.name] = job
        self._ensure_tick()

    def _start_move_base(self: Fleet, job: Job) -> None:
        name = job.handle.robot
        robot = self.robots[name]
        if robot.docked:
            self._finish(job, SOFTWARE_ERROR, f"{name} is docked: undock first")
            return
        if robot.battery_at(self.now) <= 0.0:
            self._finish(job, LOW_BATTERY, f"{name}'s battery is empty")
            return
        destination = job.handle.arg("destination")
        holder = self.spot_holder(destination, name)
        if holder is not None:
            job.phase = HELD
            self.held[name] = job
            self.record("spot_held", robot=name, location=destination, holder=holder)
            self._ensure_tick()
            return
        self._drive(job)

    def spot_holder(self: Fleet, location: str, robot: str) -> str | None:
        """The other robot that holds `location`: one driving there, or one standing at it that waits for
        no spot itself (two robots held for each other's spot both go: they pass in the aisle)."""
        pose = self.scenario.locations[location].pose
        for name in sorted(self.robots):
            if name == robot:
                continue
            job = self.jobs.get(name)
            running = job is not None and not job.result.done
            if running and job is not None and job.phase == NAVIGATE:
                if job.handle.action == "move_base" and job.handle.arg("destination") == location:
                    return name
                continue
            if running and job is not None and job.phase == HELD:
                continue
            if fmath.dist(self.robots[name].pose[:2], (pose.x, pose.y)) <= AT_LOCATION_TOLERANCE:
                return name
        return None

    def waiting_for(self: Fleet, robot: str) -> tuple[str, str, str | None] | None:
        """What keeps `robot` from going on, as (kind, name, location): the robot holding the spot its move
        waits for (with that spot), else the robot or person in its way while it makes no progress; None
        when nothing does."""
        job = self.jobs.get(robot)
        if job is not None and not job.result.done and job.phase == HELD:
            destination = job.handle.arg("destination")
            holder = self.spot_holder(destination, robot)
            return None if holder is None else ("robot", holder, destination)
        blocker = self.robots[robot].blocker if self.robots[robot].navigating else None
        return None if blocker is None else (blocker[0], blocker[1], None)

    def _drive(self: Fleet, job: Job) -> None:
        """Start the navigation of a move_base job to its destination."""
        name = job.handle.robot
        robot = self.robots[name]
        destination = self.scenario.locations[job.handle.arg("destination")].pose
        status = robot.start_navigation((destination.x, destination.y), self.now)
        if status.state is NavState.FAILED:
            self._finish(job, status.failure_kind, status.detail)
            return
        self._record_path(name)
        job.phase = NAVIGATE
        self._moving[name] = job
        self._ensure_tick()

    def _start_wait_until_loading(self: Fleet, job: Job) -> None:
        self._operator_request(job, LOAD)

    def _start_wait_until_unload(self: Fleet, job: Job) -> None:
        self._operator_request(job, UNLOAD)

    def _operator_request(self: Fleet, job: Job, kind: str) -> None:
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
        job.phase = OPERATOR
        operator.submit(Request(kind, h.robot, h.arg("o"), quantity, h.id))

    def _operator_done(self: Fleet, request: Request, outcome: Outcome) -> None:
        job = self.jobs.get(request.robot)
        if job is None or job.handle.id != request.ticket or job.phase != OPERATOR:  # stopping withdraws it
            raise AssertionError(
                f"{outcome.operator} answered {request.robot}'s request {request.ticket}, not waited for"
            )
        job.phase = ""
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

    def _start_relocalise(self: Fleet, job: Job) -> None:
        self._after(job, RECOVERY_TIME["relocalise"], "relocalise")

    def _start_back_up_and_clear(self: Fleet, job: Job) -> None:
        self._after(job, RECOVERY_TIME["back_up_and_clear"], "back_up")

    def _start_restart_software(self: Fleet, job: Job) -> None:
        self._after(job, RECOVERY_TIME["restart_software"], "restart_software")

    def _back_up(self: Fleet, robot: Robot) -> None:
        """Reverse up to BACK_UP metres along the heading while the footprint stays clear."""
        x, y, theta = robot.pose
        for distance in (BACK_UP, BACK_UP / 2):
            s, c = fmath.sincos(theta)
            bx, by = x - distance * c, y - distance * s
            if self.world.collision(bx, by, robot.radius, self.now, exclude_robot=robot.name) is None:
                robot.teleport((bx, by, theta))
                return

    def location_of(self: Fleet, robot: str) -> str | None:
        """The named location the robot stands at (within AT_LOCATION_TOLERANCE), or None."""
        nearest = self._nearest(self.robots[robot], None)
        return nearest[0] if nearest is not None and nearest[1] <= AT_LOCATION_TOLERANCE else None

    def _nearest(self: Fleet, robot: Robot, kind: str | None) -> tuple[str, float] | None:
        best = None
        for loc in self.scenario.locations.values():
            if kind is None or loc.kind == kind:
                d = fmath.dist(robot.pose[:2], (loc.pose.x, loc.pose.y))
                if best is None or d < best[1]:
                    best = (loc.name, d)
        return best
