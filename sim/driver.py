"""Drive robots through a RobotAdapter without the orchestrator: scripted steps and streams of orders.

`ScriptDriver` runs each robot's scripted actions in order (what `amrorch sim run`
does); `OrderDriver` hands continuously arriving transport orders to idle robots
(the fleet-scale benchmark). Both only start, poll and advance — the same calls
the mission engine makes — and decide nothing beyond "next step".
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from orchestrator import fmath
from orchestrator.robot import ActionHandle, ActionResult, ActionStatus
from sim.adapter import SimAdapter
from sim.specs import ScriptStep


@dataclass(slots=True)
class RobotRun:
    """What one robot's script did: finished steps and the result that ended it."""

    robot: str
    steps: int = 0
    done: int = 0
    last: ActionResult | None = None
    last_action: str = ""

    @property
    def succeeded(self) -> bool:
        return self.done == self.steps


class ScriptDriver:
    """Runs scripts: a robot's next step starts when the previous succeeded; a failure ends its script."""

    def __init__(self, adapter: SimAdapter, scripts: Mapping[str, Sequence[ScriptStep]], period: float = 0.1) -> None:
        self.adapter = adapter
        self.period = period
        self._steps = {robot: deque(steps) for robot, steps in sorted(scripts.items())}
        self.runs = {robot: RobotRun(robot, steps=len(steps)) for robot, steps in self._steps.items()}
        self._current: dict[str, ActionHandle] = {}

    def run(self, until: float) -> dict[str, RobotRun]:
        """Run until every script ended or sim time `until`."""
        while True:
            active = self._tick()
            if not active or self.adapter.now() >= until - 1e-9:
                return self.runs
            self.adapter.advance(min(self.period, until - self.adapter.now()))

    def _tick(self) -> bool:
        active = False
        for robot, queue in self._steps.items():
            handle = self._current.get(robot)
            if handle is not None:
                result = self.adapter.poll(handle)
                if not result.done:
                    active = True
                    continue
                run = self.runs[robot]
                run.last, run.last_action = result, handle.action
                del self._current[robot]
                if result.status is not ActionStatus.SUCCESS:
                    queue.clear()
                    continue
                run.done += 1
            if queue:
                step = queue.popleft()
                self._current[robot] = self.adapter.start(step.action, dict(step.args))
                active = True
        return active


# Battery fractions: below LOW a robot takes no order and docks; a docked one works again from RESUME.
LOW_BATTERY, RESUME_BATTERY = 0.25, 0.5
# A freed spot is offered to another robot only once its last robot is this far away (m).
VACATE_DISTANCE = 2.0
# A robot that fails this many steps in a row is taken out of service (a human is needed).
MAX_STRIKES = 3
# The system-level recovery tried after a failure of this kind, before driving home.
RECOVERY_FOR = {
    "CollisionWithFixedObject": "back_up_and_clear",
    "CollisionWithMovableObject": "back_up_and_clear",
    "LocalizationFailures": "relocalise",
    "SoftwareError": "restart_software",
}


@dataclass(frozen=True, slots=True)
class Order:
    id: int
    drop: str
    component_type: str
    arrived: float


@dataclass(slots=True)
class OrderStats:
    arrived: int = 0
    delivered: int = 0
    failed: int = 0
    failures: dict[str, int] = field(default_factory=dict)
    out_of_service: list[str] = field(default_factory=list)


class OrderDriver:
    """Orders (a component for a drop station) arrive as a seeded Poisson stream; idle robots take them.

    The oldest order goes to the first idle robot with a free pick face drawn by
    the driver's seeded generator. A spot (pick face, drop station) is reserved from when a robot heads
    for it until it has left it again, as a dispatcher would, so robots do not
    queue on one spot; a loaded robot whose drop is taken waits at its pick. The steps
    are move_base to the pick face, wait_until_loading, move_base to the drop,
    wait_until_unload; with no order waiting, or a low battery, a robot drives
    home and docks (and charges there before the next order). A
    failed step drops the order and frees its reservations; the robot then runs
    the matching system recovery (RECOVERY_FOR) and drives home, and after
    MAX_STRIKES failures in a row it is taken out of service.
    """

    def __init__(
        self,
        adapter: SimAdapter,
        pickups: Sequence[str],
        drops: Sequence[str],
        rate: float,
        seed: int,
        component_type: str = "box",
        period: float = 0.5,
    ) -> None:
        self.adapter = adapter
        self.pickups, self.drops = list(pickups), list(drops)
        self.rate = rate
        self.period = period
        self.component_type = component_type
        self._rng = np.random.default_rng(np.random.SeedSequence([seed, 0x0D0E]))
        self._next_arrival = fmath.exponential(self._rng, 1.0 / rate)
        self._backlog: deque[Order] = deque()
        self._plans: dict[str, deque[tuple[str, dict[str, str]]]] = {}
        self._current: dict[str, ActionHandle] = {}
        self._where: dict[str, str] = {}
        self._reserved: dict[str, str] = {}  # location -> robot
        self._vacating: dict[str, str] = {}  # reserved spots whose robot is about to leave
        self._strikes: dict[str, int] = {}  # failures in a row per robot
        self.stats = OrderStats()
        self._order_id = 0
        self._home = {spec.name: spec.start for spec in adapter.fleet.scenario.robots}
        for robot in adapter.robots():
            self._plans[robot] = deque()
            self._where[robot] = self._home[robot]

    def run(self, until: float) -> OrderStats:
        while self.adapter.now() < until - 1e-9:
            self._arrivals()
            self._tick()
            self.adapter.advance(min(self.period, until - self.adapter.now()))
        return self.stats

    def _arrivals(self) -> None:
        now = self.adapter.now()
        while self._next_arrival <= now:
            self._order_id += 1
            drop = self.drops[int(self._rng.integers(len(self.drops)))]
            self._backlog.append(Order(self._order_id, drop, self.component_type, self._next_arrival))
            self.stats.arrived += 1
            self._next_arrival += fmath.exponential(self._rng, 1.0 / self.rate)

    def _release(self, robot: str, keep: frozenset[str] = frozenset()) -> None:
        """Free the robot's reservations except `keep`; a spot it still stands on frees once it has left."""
        for location in [loc for loc, holder in self._reserved.items() if holder == robot and loc not in keep]:
            if self._distance(robot, location) < VACATE_DISTANCE:
                self._vacating[location] = robot
            else:
                del self._reserved[location]

    def _distance(self, robot: str, location: str) -> float:
        x, y, _ = self.adapter.fleet.robots[robot].pose
        pose = self.adapter.fleet.scenario.locations[location].pose
        return fmath.hypot(x - pose.x, y - pose.y)

    def _vacated(self) -> None:
        for location, robot in list(self._vacating.items()):
            if self._distance(robot, location) >= VACATE_DISTANCE:
                del self._vacating[location]
                if self._reserved.get(location) == robot:
                    del self._reserved[location]

    def _tick(self) -> None:
        self._vacated()
        for robot in self.adapter.robots():
            if robot in self.stats.out_of_service:
                continue
            handle = self._current.get(robot)
            if handle is not None:
                result = self.adapter.poll(handle)
                if not result.done:
                    continue
                del self._current[robot]
                self._finished(robot, handle, result)
            plan = self._plans[robot]
            if (
                (not plan or plan[0][0] in ("move_base", "dock"))
                and self._is_idle_or_homing(robot)
                and self._charged(robot)
            ):
                self._assign(robot)
            if plan:
                action, args = plan[0]
                if action == "move_base":
                    destination = args["destination"]
                    holder = self._reserved.get(destination)
                    if destination != self._home[robot] and holder not in (None, robot):
                        continue  # the spot is taken: wait where we are (the pick face stays ours)
                    plan.popleft()
                    args = {**args, "source": self._where[robot]}
                    # Leaving a spot frees it; the spots still ahead in the plan stay reserved.
                    ahead = {a.get("destination") or a.get("l") for _, a in plan} | {destination}
                    self._release(robot, keep=frozenset(ahead))
                    if destination != self._home[robot]:
                        self._reserved[destination] = robot
                else:
                    plan.popleft()
                self._current[robot] = self.adapter.start(action, args)

    def _finished(self, robot: str, handle: ActionHandle, result: ActionResult) -> None:
        plan = self._plans[robot]
        docked = self.adapter.fleet.robots[robot].docked
        if result.status is ActionStatus.FAILURE:
            self.stats.failed += 1
            kind = result.failure_kind or "?"
            self.stats.failures[kind] = self.stats.failures.get(kind, 0) + 1
            plan.clear()
            self._release(robot)
            self._strikes[robot] = self._strikes.get(robot, 0) + 1
            if self._strikes[robot] >= MAX_STRIKES:
                self.stats.out_of_service.append(robot)
                return
            recovery = RECOVERY_FOR.get(kind)
            if recovery is not None:
                plan.append((recovery, {"r": robot}))
        else:
            self._strikes[robot] = 0
            if handle.action == "move_base":
                self._where[robot] = handle.arg("destination")
            elif handle.action == "wait_until_unload":
                self.stats.delivered += 1
        if not plan and not docked:
            plan.extend(
                [("move_base", {"source": "", "destination": self._home[robot], "r": robot}), ("dock", {"r": robot})]
            )

    def _charged(self, robot: str) -> bool:
        """Enough battery for an order: below LOW_BATTERY a robot goes home; docked, it charges to RESUME."""
        state = self.adapter.robot_state(robot)
        return state.battery >= (RESUME_BATTERY if state.docked else LOW_BATTERY)

    def _is_idle_or_homing(self, robot: str) -> bool:
        plan = self._plans[robot]
        handle = self._current.get(robot)
        return handle is None and (not plan or plan[0][1].get("destination", self._home[robot]) == self._home[robot])

    def _assign(self, robot: str) -> None:
        free_picks = [p for p in self.pickups if p not in self._reserved]
        if not free_picks or not self._backlog:
            return
        order = self._backlog.popleft()
        pick = free_picks[int(self._rng.integers(len(free_picks)))]
        self._reserved[pick] = robot
        plan = self._plans[robot]
        plan.clear()
        if self.adapter.fleet.robots[robot].docked:
            plan.append(("undock", {"r": robot}))
        o = order.component_type
        plan.extend(
            [
                ("move_base", {"source": "", "destination": pick, "r": robot}),
                ("wait_until_loading", {"l": pick, "o": o, "r": robot}),
                ("move_base", {"source": "", "destination": order.drop, "r": robot}),
                ("wait_until_unload", {"l": order.drop, "o": o, "r": robot}),
            ]
        )
