"""Human operators at warehouses and workstations who load and unload robots.

An operator serves one request at a time, first come first served. Each service
draws four numbers from the operator's own seeded stream (duration, refusal,
partial load, partial amount), so the same seed gives the same timings. An
absent operator serves nobody; a robot that waits longer than the operator's
patience gets HumanRobotInteractionFailures. Moving components is `Inventory`'s job.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from orchestrator.robot import HUMAN_ROBOT_INTERACTION_FAILURES, OBJECT_NOT_FOUND
from sim.inventory import Inventory, InventoryChange
from sim.kernel import EventHandle, Scheduler
from sim.specs import OperatorSpec

LOAD, UNLOAD = "load", "unload"


@dataclass(frozen=True, slots=True)
class Outcome:
    """How a request ended; `failure_kind` None means served (maybe partially)."""

    operator: str
    failure_kind: str | None
    detail: str
    components: tuple[str, ...] = ()
    requested: int = 1
    changes: tuple[InventoryChange, ...] = ()


@dataclass(slots=True, eq=False)
class Request:
    """A robot waiting at an operator's location to be loaded or unloaded."""

    kind: str
    robot: str
    component: str
    quantity: int
    on_done: Callable[[Outcome], None]
    timer: EventHandle | None = field(default=None, repr=False)


class Operator:
    """One operator bound to a location, driven by the scheduler."""

    def __init__(self, spec: OperatorSpec, scheduler: Scheduler, inventory: Inventory) -> None:
        self.spec = spec
        self.name = spec.name
        self.location = spec.location
        self._sched = scheduler
        self._inventory = inventory
        self._rng = scheduler.rng(f"operator/{spec.name}")
        self._queue: list[Request] = []
        self._serving: Request | None = None
        self._service: EventHandle | None = None
        self._return: EventHandle | None = None
        self.present = True

    # -- requests ------------------------------------------------------------------

    def submit(self, request: Request) -> None:
        """Queue a request; it is served when the operator is present and free."""
        self._queue.append(request)
        if not self.present:
            self._start_patience(request)
        self._next()

    def withdraw(self, request: Request) -> None:
        """The robot stops waiting (halt): drop the request wherever it is."""
        if request is self._serving:
            self._cancel(self._service)
            self._serving = self._service = None
        elif request in self._queue:
            self._queue.remove(request)
        self._cancel(request.timer)
        request.timer = None
        self._next()

    @property
    def busy(self) -> bool:
        return self._serving is not None

    # -- presence --------------------------------------------------------------------

    def leave(self, duration: float | None) -> None:
        """Become absent (for `duration` seconds, or until `come_back`); an ongoing service restarts later."""
        self.present = False
        if self._serving is not None:
            self._cancel(self._service)
            self._queue.insert(0, self._serving)
            self._serving = self._service = None
        for request in self._queue:
            self._start_patience(request)
        self._cancel(self._return)
        self._return = self._sched.schedule_in(duration, self.come_back) if duration is not None else None

    def come_back(self) -> None:
        self.present = True
        self._return = None
        for request in self._queue:
            self._cancel(request.timer)
            request.timer = None
        self._next()

    # -- internals -----------------------------------------------------------------------

    def _start_patience(self, request: Request) -> None:
        if request.timer is None:
            request.timer = self._sched.schedule_in(self.spec.patience, self._give_up, request)

    def _give_up(self, request: Request) -> None:
        request.timer = None
        if request in self._queue:
            self._queue.remove(request)
        request.on_done(
            Outcome(
                self.name,
                HUMAN_ROBOT_INTERACTION_FAILURES,
                f"no operator at {self.location} within {self.spec.patience:g} s",
                requested=request.quantity,
            )
        )

    def _next(self) -> None:
        if not self.present or self._serving is not None or not self._queue:
            return
        request = self._queue.pop(0)
        u_time, u_refuse, u_partial, u_amount = (float(v) for v in self._rng.random(4))
        lo, hi = self.spec.load_time if request.kind == LOAD else self.spec.unload_time
        self._serving = request
        self._service = self._sched.schedule_in(
            lo + (hi - lo) * u_time, self._finish, request, u_refuse, u_partial, u_amount
        )

    def _finish(self, request: Request, u_refuse: float, u_partial: float, u_amount: float) -> None:
        self._serving = self._service = None
        outcome = self._serve(request, u_refuse, u_partial, u_amount)
        request.on_done(outcome)
        self._next()

    def _serve(self, request: Request, u_refuse: float, u_partial: float, u_amount: float) -> Outcome:
        q = request.quantity
        if u_refuse < self.spec.refuse_probability:
            return Outcome(
                self.name,
                HUMAN_ROBOT_INTERACTION_FAILURES,
                f"{self.name} refused to {request.kind} {request.component}",
                requested=q,
            )
        if request.kind == LOAD:
            pick = self._inventory.pick(self.location, request.component, q)
            destination = request.robot
        else:
            pick = self._inventory.pick(request.robot, request.component, q)
            destination = self.location
            if pick.failure_kind == OBJECT_NOT_FOUND:
                pick = type(pick)((), OBJECT_NOT_FOUND, f"{request.robot} carries no {request.component}")
        components = pick.components
        detail = pick.detail
        if pick.failure_kind is None and request.kind == LOAD and q > 1 and u_partial < self.spec.partial_probability:
            components = components[: 1 + int(u_amount * (q - 1))]
            detail = f"partial load: {len(components)} of {q}"
        changes = tuple(self._inventory.move(c, destination) for c in components)
        return Outcome(self.name, pick.failure_kind, detail, components, q, changes)

    def _cancel(self, handle: EventHandle | None) -> None:
        if handle is not None:
            self._sched.cancel(handle)
