"""Human operators at warehouses and workstations who load and unload robots.

An operator serves one request at a time, first come first served. Each service
draws four numbers from the operator's own seeded stream (duration, refusal,
partial load, partial amount), so the same seed gives the same timings. An
absent operator serves nobody; a robot that waits longer than the operator's
patience gets HumanRobotInteractionFailures. A request is data (who asks, for what,
under which ticket) and the operator's timers are named scheduler events, so an
operator's state is a snapshot (`state` / `load_state`); how a request ended goes to
the `on_done` listener its owner passes. Moving components is `Inventory`'s job.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from orchestrator.robot import HUMAN_ROBOT_INTERACTION_FAILURES, OBJECT_NOT_FOUND
from sim.inventory import Inventory, InventoryChange
from sim.kernel import EventHandle, Scheduler
from sim.specs import OperatorSpec
from sim.statecodec import Reader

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
    """A robot waiting at an operator's location to be loaded or unloaded; `ticket` tells
    the owner which of its waits this is (the fleet passes the action's handle id)."""

    kind: str
    robot: str
    component: str
    quantity: int
    ticket: int = 0
    timer: EventHandle | None = field(default=None, repr=False)

    @property
    def key(self) -> tuple[str, int]:
        return self.robot, self.ticket

    def state(self) -> dict:
        return {
            "kind": self.kind,
            "robot": self.robot,
            "component": self.component,
            "quantity": self.quantity,
            "ticket": self.ticket,
            "timer": None if self.timer is None else self.timer.seq,
        }

    @staticmethod
    def from_state(r: Reader, scheduler: Scheduler) -> Request:
        timer = r["timer"].opt_int(min_value=0)
        return Request(
            r["kind"].one_of((LOAD, UNLOAD)),
            r["robot"].str(),
            r["component"].str(),
            r["quantity"].int(min_value=1),
            r["ticket"].int(),
            None if timer is None else scheduler.pending(timer),
        )


class Operator:
    """One operator bound to a location, driven by the scheduler; `on_done(request, outcome)`
    hears how each request ended."""

    def __init__(
        self,
        spec: OperatorSpec,
        scheduler: Scheduler,
        inventory: Inventory,
        on_done: Callable[[Request, Outcome], None],
    ) -> None:
        self.spec = spec
        self.name = spec.name
        self.location = spec.location
        self._sched = scheduler
        self._inventory = inventory
        self._on_done = on_done
        source = f"operator/{spec.name}"
        self._rng = scheduler.rng(source)
        self._on_finish, self._on_give_up, self._on_return = (f"{source}:{e}" for e in ("finish", "give_up", "return"))
        scheduler.register(self._on_finish, self._finish)
        scheduler.register(self._on_give_up, self._give_up)
        scheduler.register(self._on_return, self.come_back)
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

    def withdraw(self, robot: str, ticket: int) -> None:
        """The robot stops waiting (halt): drop its request wherever it is."""
        request = self._serving
        if request is not None and request.key == (robot, ticket):
            self._cancel(self._service)
            self._serving = self._service = None
        else:
            request = self._queued(robot, ticket)
            if request is not None:
                self._queue.remove(request)
        if request is not None:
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
        self._return = self._sched.schedule_in(duration, self._on_return) if duration is not None else None

    def come_back(self) -> None:
        self.present = True
        self._return = None
        for request in self._queue:
            self._cancel(request.timer)
            request.timer = None
        self._next()

    # -- internals -----------------------------------------------------------------------

    def _queued(self, robot: str, ticket: int) -> Request | None:
        return next((r for r in self._queue if r.key == (robot, ticket)), None)

    def _start_patience(self, request: Request) -> None:
        if request.timer is None:
            request.timer = self._sched.schedule_in(self.spec.patience, self._on_give_up, request.robot, request.ticket)

    def _give_up(self, robot: str, ticket: int) -> None:
        request = self._queued(robot, ticket)
        if request is None:  # a patience timer is cancelled whenever its request leaves the queue
            raise AssertionError(f"{self.name}: patience ran out for {robot}'s request {ticket}, which is not queued")
        request.timer = None
        self._queue.remove(request)
        self._on_done(
            request,
            Outcome(
                self.name,
                HUMAN_ROBOT_INTERACTION_FAILURES,
                f"no operator at {self.location} within {self.spec.patience:g} s",
                requested=request.quantity,
            ),
        )

    def _next(self) -> None:
        if not self.present or self._serving is not None or not self._queue:
            return
        request = self._queue.pop(0)
        u_time, u_refuse, u_partial, u_amount = (float(v) for v in self._rng.random(4))
        lo, hi = self.spec.load_time if request.kind == LOAD else self.spec.unload_time
        self._serving = request
        self._service = self._sched.schedule_in(lo + (hi - lo) * u_time, self._on_finish, u_refuse, u_partial, u_amount)

    def _finish(self, u_refuse: float, u_partial: float, u_amount: float) -> None:
        request = self._serving  # a service is cancelled whenever its request stops being served
        assert request is not None
        self._serving = self._service = None
        outcome = self._serve(request, u_refuse, u_partial, u_amount)
        self._on_done(request, outcome)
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

    # -- snapshots ---------------------------------------------------------------------------

    def state(self) -> dict:
        """Presence, the queue, who is being served and the pending timers, as JSON data."""
        return {
            "present": self.present,
            "queue": [r.state() for r in self._queue],
            "serving": None if self._serving is None else self._serving.state(),
            "service": None if self._service is None else self._service.seq,
            "return": None if self._return is None else self._return.seq,
        }

    def load_state(self, r: Reader) -> None:
        """Take a `state` back; the scheduler has been restored (its RNG carries the draws)."""
        sched = self._sched
        self.present = r["present"].bool()
        self._queue = [Request.from_state(item, sched) for item in r["queue"].list()]
        self._serving = None if r["serving"].is_null else Request.from_state(r["serving"], sched)
        service, back = r["service"].opt_int(min_value=0), r["return"].opt_int(min_value=0)
        self._service = None if service is None else sched.pending(service)
        self._return = None if back is None else sched.pending(back)
        if (self._serving is None) != (self._service is None):
            raise r["service"].error("a request is served exactly while a service event is pending")
