"""A robot's state as JSON data, and back: the part of `sim.robot.Robot` that snapshots write and read.

Pose, speeds, battery and its timestamp, flags, odometer, goal, navigation status and
mode with every timer, backoff, blocker and index, the reference path as its recipe
(rebuilt on first use after a restore), the MPC's warm start (its controller rebuilt on
first use), and what the other robots see of this one. `RobotState` is a mixin: the
fields are the robot's; it decides nothing about motion.
"""

from __future__ import annotations

import copy
from typing import TYPE_CHECKING

from sim.mpc import LtvMpc
from sim.navstatus import FAILURE_KINDS, NavState, NavStatus
from sim.refpath import RefPath
from sim.statecodec import Reader

if TYPE_CHECKING:
    from sim.robot import Robot

MODES = ("", "align", "track", "stop", "wait")


class RobotState:
    """Robot.state() / Robot.load_state() (a mixin: every attribute it touches is the robot's)."""

    def state(self: Robot) -> dict:
        """Everything the robot's future depends on, as JSON data (the path as its recipe)."""
        st = self.status
        x, y, th, v = self.world.bodies.published(self._slot)
        return {
            "pose": [self._x, self._y, self._th],
            "v": self.v,
            "w": self.w,
            "battery": [self._battery, self._battery_t],
            "localised": self.localised,
            "docked": self.docked,
            "odometer": self.odometer,
            "goal": None if self.goal is None else list(self.goal),
            "status": [st.state.value, st.failure_kind, st.detail],
            "mode": self._mode,
            "watch": list(self._watch),
            "blocker": None if self._blocker is None else list(self._blocker),
            "blocked_since": self._blocked_since,
            "next_replan": self._next_replan,
            "wait_backoff": self._wait_backoff,
            "path_version": self._path_version,
            "index": self._index,
            "tau": self._tau,
            "path": self._path_recipe_now(),
            "mpc": self._mpc_state_now(),
            "published": [x, y, th, v],  # what the others see of this robot
        }

    def _path_recipe_now(self: Robot) -> dict | None:
        if self._path_recipe is not None:
            return copy.deepcopy(self._path_recipe)
        return None if self._path is None else self._path.recipe()

    def _mpc_state_now(self: Robot) -> dict | None:
        if self._mpc_warm is not None:
            return {"dt": self._mpc_dt, **copy.deepcopy(self._mpc_warm)}
        return None if self._mpc is None else {"dt": self._mpc_dt, **self._mpc.warm_state()}

    def load_state(self: Robot, r: Reader) -> None:
        """Take a `state()` back (this robot was built with the same name and parameters)."""
        self._x, self._y, self._th = r["pose"].floats(3)
        self.v, self.w = r["v"].float(), r["w"].float()
        self._battery, self._battery_t = r["battery"].floats(2)
        self.localised, self.docked = r["localised"].bool(), r["docked"].bool()
        self.odometer = r["odometer"].float()
        goal = r["goal"]
        self.goal = None if goal.is_null else tuple(goal.floats(2))  # type: ignore[assignment]
        state, kind, detail = r["status"].list(3)
        nav_state = NavState(state.one_of(tuple(s.value for s in NavState)))
        failure = kind.opt_str()
        if (nav_state is NavState.FAILED) != (failure is not None) or (failure and failure not in FAILURE_KINDS):
            raise kind.error(f"a {nav_state.value} navigation cannot have failure kind {failure!r}")
        self.status = NavStatus(nav_state, failure, detail.str())
        self._mode = r["mode"].one_of(MODES)
        wx, wy, wt = r["watch"].floats(3)
        self._watch = (wx, wy, wt)
        blocker = r["blocker"]
        self._blocker = None if blocker.is_null else tuple(b.str() for b in blocker.list(2))  # type: ignore[assignment]
        self._blocked_since = r["blocked_since"].float()
        self._next_replan = r["next_replan"].float()
        self._wait_backoff = r["wait_backoff"].float()
        self._path_version = r["path_version"].int(min_value=-1)
        self._index = r["index"].int(min_value=0)
        self._tau = r["tau"].float()
        self.path = None
        if not r["path"].is_null:
            self._path_recipe = RefPath.read_recipe(r["path"])
        if self._mode in ("align", "track", "stop") and self._path_recipe is None:
            raise r["mode"].error(f"{self._mode!r} needs a path")
        mpc = r["mpc"]
        self._mpc, self._mpc_warm, self._mpc_dt = None, None, 0.0
        if not mpc.is_null:
            self._mpc_dt = mpc["dt"].float()
            if not self._mpc_dt > 0:
                raise mpc["dt"].error(f"must be positive, got {self._mpc_dt}")
            self._mpc_warm = LtvMpc.read_warm_state(mpc, self.params.mpc(self._mpc_dt))
        self.world.robot_moved(self._slot, *r["published"].floats(4))
