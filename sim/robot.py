"""A simulated AMR: unicycle kinematics with limits, battery, localisation, and navigation
(global A* path, fillet-rounded reference, LTV-MPC tracking, stop-and-replan, stuck timeout).

The fleet loop calls `control_step(now, dt)` only while `navigating`; an idle
robot costs nothing (its battery is brought up to date lazily from sim time).
Its whole state (pose, battery, navigation timers, the reference path's recipe, the
MPC's warm start) is a snapshot: `state()` / `load_state()`. It knows no actions or
missions: the adapter maps NavStatus onto action results.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from orchestrator import fmath
from sim.mpc import LtvMpc, MpcParams, wrap_angle
from sim.navstatus import (
    ARRIVED,
    COLLISION_FIXED,
    COLLISION_MOVABLE,
    IDLE,
    LOCALIZATION,
    LOW_BATTERY,
    PATH_PLANNING,
    RUNNING,
    NavState,
    NavStatus,
    RobotStateError,
)
from sim.pathplan import plan_path
from sim.refpath import RefPath
from sim.robotstate import RobotState
from sim.world import World


@dataclass(frozen=True, slots=True)
class RobotParams:
    """Limits and footprint; battery is a fraction in [0, 1]."""

    v_max: float = 1.0
    w_max: float = 1.5
    a_max: float = 0.8
    alpha_max: float = 3.0
    radius: float = 0.3
    drain_per_m: float = 0.0005
    drain_per_s: float = 0.00005
    charge_per_s: float = 0.0005
    planning_margin: float = 0.1  # extra inflation so tracking error never touches walls
    goal_tolerance: float = 0.05
    stuck_timeout: float = 30.0  # no 0.25 m of progress for this long -> navigation fails
    replan_interval: float = 1.0
    lookahead: float = 1.5

    def __post_init__(self) -> None:
        for name in (
            "v_max",
            "w_max",
            "a_max",
            "alpha_max",
            "radius",
            "goal_tolerance",
            "stuck_timeout",
            "replan_interval",
            "lookahead",
        ):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ValueError(f"RobotParams.{name} must be a positive number, got {value!r}")
        for name in ("drain_per_m", "drain_per_s", "charge_per_s", "planning_margin"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise ValueError(f"RobotParams.{name} must be a number >= 0, got {value!r}")

    def mpc(self, dt: float) -> MpcParams:
        return MpcParams(dt=dt, v_max=self.v_max, w_max=self.w_max, a_max=self.a_max, alpha_max=self.alpha_max)


_ALIGN_START, _ALIGN_DONE = 0.35, 0.05  # rad: rotate in place before tracking when off by more
_YIELD_TIME = 3.0  # s a robot stands still for another robot that has priority
_LOCAL_RANGE = 5.0  # m: people and parked robots farther along the path are not planned around


class Robot(RobotState):
    """One robot in a World. Pose is (x, y, theta); velocity is (v, omega)."""

    def __init__(
        self, name: str, params: RobotParams, pose: tuple[float, float, float], world: World, now: float = 0.0
    ) -> None:
        self.name = name
        self.params = params
        self.world = world
        self._x, self._y, self._th = (float(v) for v in pose)
        self.v = self.w = 0.0
        self._battery, self._battery_t = 1.0, float(now)
        self.localised = True
        self.docked = False
        self.odometer = 0.0
        self.goal: tuple[float, float] | None = None
        self._path: RefPath | None = None
        self._path_recipe: dict | None = None  # a restored path not built yet (see `path`)
        self.status = IDLE
        self._mpc: LtvMpc | None = None
        self._mpc_warm: dict | None = None  # a restored controller not built yet (see _track)
        self._mpc_dt = 0.0
        self._mode = ""
        # Navigation's bookkeeping; start_navigation and _replan set it before any use.
        self._watch = (self._x, self._y, float(now))  # where and when progress was last seen
        self._blocker: tuple[str, str] | None = None
        self._blocked_since = float(now)
        self._next_replan = float(now)
        self._wait_backoff = 0.5
        self._path_version = -1
        self._index = 0
        self._tau = 0.0
        self._slot = world.add_robot(self)

    # state ----------------------------------------------------------------------
    @property
    def pose(self) -> tuple[float, float, float]:
        return self._x, self._y, self._th

    @property
    def path(self) -> RefPath | None:
        """The reference path tracked (or last tracked); a restored one is rebuilt on first use."""
        if self._path_recipe is not None:
            recipe, self._path_recipe = self._path_recipe, None
            self._path = RefPath.from_recipe(recipe, f"snapshot: the path of robot {self.name}")
        return self._path

    @path.setter
    def path(self, value: RefPath | None) -> None:
        self._path, self._path_recipe = value, None

    @property
    def radius(self) -> float:
        return self.params.radius

    @property
    def mode(self) -> str:
        """What navigation is doing: "align", "track", "stop", "wait", or "" when not navigating."""
        return self._mode

    @property
    def navigating(self) -> bool:
        return self.status.state is NavState.RUNNING

    @property
    def blocker(self) -> tuple[str, str] | None:
        """(kind, name) of the person or robot last seen in the way, while no progress has been made since."""
        return self._blocker

    def stalled_for(self, now: float) -> float:
        """Seconds since navigation last made 0.25 m of progress (0 when not navigating)."""
        return now - self._watch[2] if self.navigating else 0.0

    @property
    def battery(self) -> float:
        """Battery level as of the last update (see battery_at)."""
        return self._battery

    def battery_at(self, now: float) -> float:
        """Bring the battery up to `now` (time drain, or charging while docked) and return it."""
        dt = now - self._battery_t
        if dt > 0:
            p = self.params
            rate = p.charge_per_s if self.docked else -p.drain_per_s
            self._battery = min(1.0, max(0.0, self._battery + rate * dt))
            self._battery_t = now
        return self._battery

    def battery_level(self, now: float) -> float:
        """The battery at `now` without bringing it up to date: what an observer reads, which must
        not change the simulation (`battery_at` advances the stored level, in chunks that round)."""
        dt = now - self._battery_t
        if dt <= 0:
            return self._battery
        p = self.params
        rate = p.charge_per_s if self.docked else -p.drain_per_s
        return min(1.0, max(0.0, self._battery + rate * dt))

    def drain(self, amount: float, now: float) -> None:
        """Remove `amount` of charge at once (fault injection)."""
        self._battery = max(0.0, self.battery_at(now) - amount)

    def lose_localisation(self) -> None:
        self.localised = False

    def relocalise(self) -> None:
        self.localised = True

    def dock(self, now: float) -> None:
        self.battery_at(now)
        self.docked = True

    def undock(self, now: float) -> None:
        self.battery_at(now)
        self.docked = False

    def teleport(self, pose: tuple[float, float, float]) -> None:
        """Set the pose directly (scenario setup, not motion)."""
        self._x, self._y, self._th = (float(v) for v in pose)
        self._publish()

    def _publish(self) -> None:
        self.world.robot_moved(self._slot, self._x, self._y, self._th, self.v)

    # navigation -----------------------------------------------------------------
    def start_navigation(self, goal_xy: tuple[float, float], now: float) -> NavStatus:
        """Plan to `goal_xy` and start moving on the next control step; returns RUNNING or FAILED."""
        if self.docked:
            raise RobotStateError(f"robot {self.name!r} is docked: undock before navigating")
        self.battery_at(now)
        self.goal = (float(goal_xy[0]), float(goal_xy[1]))
        self.status = RUNNING
        self._watch = (self._x, self._y, now)
        self._blocker = None
        self._blocked_since = now
        self._next_replan = now
        self._wait_backoff = 0.5
        if not self.localised:
            return self._fail(LOCALIZATION, f"robot {self.name} is not localised")
        if fmath.hypot(self.goal[0] - self._x, self.goal[1] - self._y) < self.params.goal_tolerance:
            self.status = ARRIVED
            return self.status
        self._replan(now)
        return self.status

    def cancel_navigation(self) -> None:
        """Stop at once and forget the goal (halt)."""
        self.v = self.w = 0.0
        self._publish()
        self.status = IDLE
        self.goal = None
        self._mode = ""

    def _fail(self, kind: str, detail: str) -> NavStatus:
        self.v = self.w = 0.0
        self._publish()
        self.status = NavStatus.failed(kind, detail)
        self._mode = ""
        return self.status

    def _replan(self, now: float) -> None:
        """Plan from here: the cached persistent path if no person or robot is on it, else A*
        on everything seen now; if only people or robots are in the way, wait and retry
        (backing off to 4 x replan_interval); if even the persistent world has no path, fail."""
        p, world = self.params, self.world
        start, goal = (self._x, self._y), self.goal
        inflate = p.radius + p.planning_margin
        persistent = world.persistent_path(start, goal, inflate) or world.persistent_path(start, goal, p.radius)
        if persistent is None:
            self._fail(
                PATH_PLANNING, f"no path from ({start[0]:.2f}, {start[1]:.2f}) to ({goal[0]:.2f}, {goal[1]:.2f})"
            )
            return
        # Plan round people and parked robots near us only: robots on their way, and
        # anything farther than _LOCAL_RANGE, will likely have moved when we get there
        # (the look-ahead stops us if not, and we replan then).
        in_way = self._what_blocks(persistent, now, stationary_robots_only=True, within=_LOCAL_RANGE)
        near = (start[0], start[1], _LOCAL_RANGE)
        points = (
            persistent
            if in_way is None
            else (
                plan_path(world.planning_grid(now, inflate, self.name, near=near), start, goal)
                or plan_path(world.planning_grid(now, p.radius, self.name, near=near), start, goal)
            )
        )
        if points is None:
            if self._blocker is None:
                self._blocker = in_way or self._what_blocks(persistent, now)
            self._mode = "wait"
            self._wait_backoff = min(4.0, 2.0 * self._wait_backoff)
            self._next_replan = now + p.replan_interval * self._wait_backoff
            return
        self._wait_backoff = 0.5
        # Fillets keep clear of walls and boxes, and of the people and robots planned round.
        keep_off = p.radius + p.planning_margin / 2
        check = (
            world.planning_grid(now, keep_off, transient=False)
            if in_way is None
            else world.planning_grid(now, keep_off, self.name, near=near)
        )
        self._path_version = world.version
        self.path = path = RefPath(points, v_max=p.v_max, w_max=p.w_max, a_max=0.8 * p.a_max, v_start=0.0, check=check)
        self._index = 0
        self._tau = 0.0
        err = float(wrap_angle(path.theta[min(len(path) - 1, 10)] - self._th))
        self._mode = "align" if abs(err) > _ALIGN_START else "track"

    def _what_blocks(
        self,
        points: list[tuple[float, float]],
        now: float,
        stationary_robots_only: bool = False,
        within: float = math.inf,
    ) -> tuple[str, str] | None:
        """The first person or robot on the path within `within` metres along it, or None."""
        pts = np.asarray(points)
        seg = [np.linspace(a, b, max(2, int(fmath.hypot(*(b - a)) / 0.05) + 1)) for a, b in zip(pts, pts[1:])]
        xy = np.vstack(seg) if seg else pts
        if math.isfinite(within):
            step = np.diff(xy, axis=0)
            along = np.concatenate(([0.0], np.cumsum(fmath.hypot_array(step[:, 0], step[:, 1]))))
            xy = xy[: int(np.searchsorted(along, within, side="right"))]
        hit = self.world.first_blocked(
            xy[:, 0],
            xy[:, 1],
            self.params.radius + 0.02,
            now,
            self.name,
            origin=(self._x, self._y),
            stationary_robots_only=stationary_robots_only,
        )
        return None if hit is None or hit[1][0] == "fixed" else hit[1]

    def control_step(self, now: float, dt: float = 0.1) -> NavStatus:
        """Run one control period [now, now + dt): checks, then stop / align / track, then move.

        RUNNING while on the way (also while stopped for an obstacle or waiting for
        a person or robot to clear); ARRIVED within goal_tolerance; FAILED with a
        failure kind otherwise. Not navigating: returns the last status and does nothing.
        """
        if not self.navigating:
            return self.status
        p = self.params
        if self.battery_at(now) <= 0.0:
            return self._fail(LOW_BATTERY, f"robot {self.name}: battery empty")
        if not self.localised:
            return self._fail(LOCALIZATION, f"robot {self.name} lost localisation at ({self._x:.2f}, {self._y:.2f})")
        wx, wy, wt = self._watch
        if fmath.hypot(self._x - wx, self._y - wy) > 0.25:
            self._watch = (self._x, self._y, now)
            self._blocker = None
        elif now - wt > p.stuck_timeout:
            if self._blocker is not None:
                kind, name = self._blocker
                return self._fail(PATH_PLANNING, f"blocked by {kind} {name} for {now - self._blocked_since:.0f} s")
            return self._fail(PATH_PLANNING, f"no progress for {now - wt:.0f} s")

        if self._mode == "wait":
            if now >= self._next_replan:
                self._replan(now)
            if self._mode == "wait" or not self.navigating:
                return self.status
        if self._mode in ("align", "track"):
            self._check_ahead(now)
        if self._mode == "stop":
            self.v = _toward(self.v, 0.0, p.a_max * dt)
            self.w = _toward(self.w, 0.0, p.alpha_max * dt)
            if self.v == 0.0 and self.w == 0.0:
                blocker = self._blocker
                if blocker is not None and blocker[0] == "robot" and blocker[1] < self.name:
                    # Two robots in each other's way: the one whose name sorts later yields
                    # (stands still for a while), so the other plans round a parked robot.
                    self._next_replan = max(self._next_replan, now + _YIELD_TIME)
                if now >= self._next_replan:
                    self._replan(now)
                    self._next_replan = now + p.replan_interval
                else:  # replanned a moment ago and blocked again: wait, don't replan every step
                    self._mode = "wait"
                if not self.navigating or self._mode == "wait":
                    self._publish()  # others must see that this robot now stands still
                    return self.status
        elif self._mode == "align":
            self._align(dt)
        elif self._mode == "track":
            self._track(dt)
        self._integrate(dt)
        return self._after_motion(now + dt)

    def _check_ahead(self, now: float) -> None:
        path = self.path
        dist = max(self.params.lookahead, self.v * self.v / (2 * self.params.a_max) + 0.5)
        # The path was clear of walls and boxes when planned: while the geometry is unchanged
        # and no person or robot is within reach, there is nothing to look at.
        if self.world.version == self._path_version and not self.world.transient_near(
            self._x, self._y, dist + self.params.radius + 0.02, now, self.name, predict=1.0
        ):
            return
        sl = path.points_ahead(self._index, dist, 3)
        hit = self.world.first_blocked(
            path.x[sl],
            path.y[sl],
            self.params.radius + 0.02,
            now,
            exclude_robot=self.name,
            origin=(self._x, self._y),
            predict=1.0,
        )
        if hit is not None:
            if self._blocker is None:
                self._blocked_since = now
            self._blocker = hit[1]
            self._mode = "stop"

    def _align(self, dt: float) -> None:
        p, path = self.params, self.path
        self._index = path.project(self._x, self._y, self._index)
        ahead = min(len(path) - 1, self._index + 10)
        err = float(wrap_angle(path.theta[ahead] - self._th))
        if abs(err) < _ALIGN_DONE:
            self._mode = "track"
            self._tau = float(path.t[self._index])
            self._track(dt)
            return
        self.v = _toward(self.v, 0.0, p.a_max * dt)
        want = max(-p.w_max, min(p.w_max, 2.0 * err))
        # brake in time: |w| <= sqrt(2 alpha |err|)
        cap = math.sqrt(2 * p.alpha_max * abs(err))
        want = max(-cap, min(cap, want))
        self.w = _toward(self.w, want, p.alpha_max * dt)

    def _track(self, dt: float) -> None:
        p, path = self.params, self.path
        if self._mpc is None or self._mpc_dt != dt:
            warm, self._mpc_warm = self._mpc_warm, None
            params = p.mpc(dt)
            self._mpc = LtvMpc(params) if warm is None or self._mpc_dt != dt else LtvMpc.restored(params, warm)
            self._mpc_dt = dt
        self._index = path.project(self._x, self._y, self._index)
        s_ref = path.s_at(self._tau)
        if s_ref - path.s[self._index] > 0.3:  # fell far behind: re-anchor the reference
            self._tau = float(path.t[self._index])
        ref = path.window(self._tau, self._mpc.p.horizon, dt)
        res = self._mpc.control((self._x, self._y, self._th), ref, (self.v, self.w))
        self._tau += dt
        self.v = max(0.0, self.v - p.a_max * dt, min(p.v_max, self.v + p.a_max * dt, res.v))
        self.w = max(-p.w_max, self.w - p.alpha_max * dt, min(p.w_max, self.w + p.alpha_max * dt, res.w))

    def _integrate(self, dt: float) -> None:
        v, w, th = self.v, self.w, self._th
        s0, c0 = fmath.sincos(th)
        if abs(w) > 1e-9:
            s1, c1 = fmath.sincos(th + w * dt)
            self._x += v / w * (s1 - s0)
            self._y -= v / w * (c1 - c0)
        else:
            self._x += v * dt * c0
            self._y += v * dt * s0
        self._th = math.remainder(th + w * dt, math.tau)
        self._publish()
        d = abs(v) * dt
        self.odometer += d
        self._battery = max(0.0, self._battery - self.params.drain_per_m * d)

    def _after_motion(self, t: float) -> NavStatus:
        p = self.params
        hit = self.world.collision(self._x, self._y, p.radius, t, exclude_robot=self.name)
        if hit is not None:
            kind, name = hit
            if kind == "fixed":
                return self._fail(
                    COLLISION_FIXED, f"robot {self.name} hit the {name} at ({self._x:.2f}, {self._y:.2f})"
                )
            if kind == "movable" or self._closing_on(kind, name, t):
                # A person or robot walking into this robot's side or back is not its collision.
                return self._fail(
                    COLLISION_MOVABLE, f"robot {self.name} touched {kind} {name} at ({self._x:.2f}, {self._y:.2f})"
                )
        gx, gy = self.path.goal if self.path is not None else self.goal
        if self._mode == "track" and fmath.hypot(self._x - gx, self._y - gy) < p.goal_tolerance and self.v < 0.1:
            self.v = self.w = 0.0
            self._publish()
            self.status = ARRIVED
            self._mode = ""
        return self.status

    def _closing_on(self, kind: str, name: str, t: float) -> bool:
        if kind == "robot":
            ox, oy, _ = self.world.robots[name].pose
        else:
            ox, oy = self.world.people[name].position(t)
        dx, dy = ox - self._x, oy - self._y
        d = fmath.hypot(dx, dy) or 1.0
        s, c = fmath.sincos(self._th)
        return self.v * (c * dx + s * dy) / d > 0.05


def _toward(value: float, target: float, step: float) -> float:
    if value < target:
        return min(target, value + step)
    return max(target, value - step)
