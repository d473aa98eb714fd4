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

from orchestrator.robot import ActionHandle, ActionResult, ActionStatus
from sim.adapter import SimAdapter
from sim.scenario import ScriptStep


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
                if result.status is ActionStatus.FAILURE:
                    queue.clear()
                    continue
                run.done += 1
            if queue:
                step = queue.popleft()
                self._current[robot] = self.adapter.start(step.action, dict(step.args))
                active = True
        return active


@dataclass(frozen=True, slots=True)
class Order:
    id: int
    pickup: str
    drop: str
    component_type: str
    arrived: float


@dataclass(slots=True)
class OrderStats:
    arrived: int = 0
    delivered: int = 0
    failed: int = 0
    failures: dict[str, int] = field(default_factory=dict)


class OrderDriver:
    """Orders arrive as a Poisson stream (seeded) and go to idle robots, oldest first.

    Each order is move_base to the pickup, wait_until_loading, move_base to the
    drop, wait_until_unload; a failed step drops the order and frees the robot.
    Robots start docked and undock first.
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
        self._next_arrival = float(self._rng.exponential(1.0 / rate))
        self._backlog: deque[Order] = deque()
        self._plans: dict[str, deque[tuple[str, dict[str, str]]]] = {}
        self._current: dict[str, ActionHandle] = {}
        self._where: dict[str, str] = {}
        self.stats = OrderStats()
        self._order_id = 0
        starts = {spec.name: spec.start for spec in adapter.fleet.scenario.robots}
        for robot in adapter.robots():
            self._plans[robot] = deque([("undock", {"r": robot})])
            self._where[robot] = starts[robot]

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
            pickup = self.pickups[int(self._rng.integers(len(self.pickups)))]
            drop = self.drops[int(self._rng.integers(len(self.drops)))]
            self._backlog.append(Order(self._order_id, pickup, drop, self.component_type, self._next_arrival))
            self.stats.arrived += 1
            self._next_arrival += float(self._rng.exponential(1.0 / self.rate))

    def _tick(self) -> None:
        for robot in self.adapter.robots():
            handle = self._current.get(robot)
            if handle is not None:
                result = self.adapter.poll(handle)
                if not result.done:
                    continue
                del self._current[robot]
                plan = self._plans[robot]
                if result.status is ActionStatus.FAILURE:
                    self.stats.failed += 1
                    kind = result.failure_kind or "?"
                    self.stats.failures[kind] = self.stats.failures.get(kind, 0) + 1
                    plan.clear()
                elif handle.action == "move_base":
                    self._where[robot] = handle.arg("destination")
                elif handle.action == "wait_until_unload":
                    self.stats.delivered += 1
            plan = self._plans[robot]
            if not plan and self._backlog:
                order = self._backlog.popleft()
                here = self._where[robot]
                o = order.component_type
                plan.extend([
                    ("move_base", {"source": here, "destination": order.pickup, "r": robot}),
                    ("wait_until_loading", {"l": order.pickup, "o": o, "r": robot}),
                    ("move_base", {"source": order.pickup, "destination": order.drop, "r": robot}),
                    ("wait_until_unload", {"l": order.drop, "o": o, "r": robot}),
                ])
            if plan:
                action, args = plan.popleft()
                self._current[robot] = self.adapter.start(action, args)
