"""Goals as the HTTP API takes them: the request schema, its check against the world model, acceptance.

A goal is accepted by appending `PolicyConfigured` and `GoalAccepted` to a new
mission stream in one batch; the worker picks it up from the log. An
`Idempotency-Key` becomes the append's command id, so a repeated request returns
the first mission and writes nothing. It does not run missions (`worker.py`).
"""

from __future__ import annotations

import threading
import uuid
from collections import Counter
from dataclasses import dataclass
from typing import Annotated, Any, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field

from orchestrator.dispatch.desk import DispatchDesk
from orchestrator.errors import ConcurrencyError
from orchestrator.events import GoalAccepted, PolicyConfigured
from orchestrator.knowledge.result_formats import excerpt
from orchestrator.knowledge.world import WorldModel
from orchestrator.mission.energy import DOCKING_STATION
from orchestrator.mission.state import MissionOrder
from orchestrator.runtime.fleet_index import world_at
from orchestrator.service.inbox import component_facts
from orchestrator.store import NO_STREAM, EventStore
from orchestrator.vocabulary import WORLD_STREAM

_ID = r"^[A-Za-z0-9][A-Za-z0-9_.:-]{0,63}$"
#: Longest name of a world-model thing (robot, location, component, type) a request may carry.
NAME_LENGTH = 64
#: Longest Idempotency-Key: the command id `goal:<key>` must fit the log's command id column (200).
IDEMPOTENCY_KEY_LENGTH = 128
#: Visible ASCII only, so a key reads the same in every log and header.
IDEMPOTENCY_KEY = r"^[\x21-\x7e]+$"
#: Longest quantity an order or an answer may name.
MAX_QUANTITY = 1000
#: Models take JSON types as they are: `true` is no integer and `"1"` no number.
_STRICT = ConfigDict(extra="forbid", strict=True)


def _integral(value: Any) -> Any:
    # JSON (and JSON Schema's "integer") does not tell 3 from 3.0; a fraction stays a float and is refused.
    return int(value) if isinstance(value, float) and value.is_integer() else value


#: An integer as JSON has them: 3 and 3.0, never true, "3" or 3.5 (constraints before the validator, so
#: the JSON Schema keeps them as minimum/maximum).
ORDER_QUANTITY = Annotated[int, Field(ge=1, le=MAX_QUANTITY), BeforeValidator(_integral)]
ANSWER_QUANTITY = Annotated[int, Field(ge=0, le=MAX_QUANTITY), BeforeValidator(_integral)]


class OrderIn(BaseModel):
    model_config = _STRICT

    order_id: str = Field(pattern=_ID)
    component_type: str = Field(min_length=1, max_length=NAME_LENGTH)
    component: str | None = Field(default=None, min_length=1, max_length=NAME_LENGTH)
    destination: str = Field(min_length=1, max_length=NAME_LENGTH)
    quantity: ORDER_QUANTITY = 1
    priority: Literal["HighPriority", "LowPriority"] = "LowPriority"
    time_constraint: Literal["TightSchedule", "FlexibleSchedule"] = "FlexibleSchedule"


class GoalIn(BaseModel):
    """POST /goals body."""

    model_config = _STRICT

    #: None: the fleet chooses (the dispatcher's TaskAssigned).
    robot: str | None = Field(default=None, min_length=1, max_length=NAME_LENGTH)
    orders: list[OrderIn] = Field(min_length=1, max_length=100)
    mission_id: str | None = Field(default=None, pattern=_ID)


class ServiceIn(BaseModel):
    """POST /robots/{robot}/service body: take the robot out of service or return it."""

    model_config = _STRICT

    in_service: bool
    operator: str = Field(default="operator", min_length=1, max_length=NAME_LENGTH)
    reason: str = Field(default="", max_length=2000)


class CancelIn(BaseModel):
    """POST /missions/{id}/cancel body."""

    model_config = _STRICT

    operator: str = Field(default="operator", min_length=1, max_length=NAME_LENGTH)
    reason: str = Field(default="", max_length=2000)


#: Latest deadline a PATCH may set (sim seconds: a year).
MAX_DEADLINE = 366 * 24 * 3600.0


def _number(value: Any) -> Any:
    # JSON does not tell 3 from 3.0: an integral deadline is a number too (strict mode refuses ints).
    return float(value) if isinstance(value, int) and not isinstance(value, bool) else value


class MissionPatchIn(BaseModel):
    """PATCH /missions/{id} body: a new priority for its open orders and/or a deadline (sim time, s)."""

    # At least one of the two, as the document says it (a patch that changes nothing is a 422).
    model_config = ConfigDict(
        extra="forbid",
        strict=True,
        json_schema_extra={
            "anyOf": [
                {"required": ["priority"], "properties": {"priority": {"type": "string"}}},
                {"required": ["deadline"], "properties": {"deadline": {"type": "number"}}},
            ]
        },
    )

    priority: Literal["HighPriority", "LowPriority"] | None = None
    deadline: Annotated[float, Field(ge=0.0, le=MAX_DEADLINE), BeforeValidator(_number)] | None = None
    operator: str = Field(default="operator", min_length=1, max_length=NAME_LENGTH)


class PlanIn(BaseModel):
    """POST /missions/{id}/plan body: PDDL plan text, one `(action arg ...)` a line (`;` comments)."""

    model_config = _STRICT

    plan: str = Field(min_length=1, max_length=20_000)
    author: str = Field(default="operator", min_length=1, max_length=NAME_LENGTH)


class AnswerIn(BaseModel):
    """POST /operator/requests/{id} body: one of the actions of Fig. 14."""

    model_config = _STRICT

    action: Literal["confirm", "retry", "partial", "change_destination", "abort"]
    quantity: ANSWER_QUANTITY | None = None
    destination: str | None = Field(default=None, min_length=1, max_length=NAME_LENGTH)
    operator: str = Field(default="operator", min_length=1, max_length=NAME_LENGTH)
    note: str = Field(default="", max_length=2000)


@dataclass(frozen=True, slots=True)
class FieldProblem:
    """What is wrong with one field, as FastAPI reports validation errors (loc, msg, type)."""

    loc: tuple[str | int, ...]
    msg: str
    input: Any = None

    def as_json(self) -> dict[str, Any]:
        return {
            "loc": list(self.loc),
            "msg": self.msg,
            "type": "value_error.unknown_object",
            "input": input_excerpt(self.input),
        }


def input_excerpt(value: Any, limit: int = 80) -> Any:
    """What of a client's input an error may echo: short strings and scalars whole, the rest cut or left out."""
    if isinstance(value, str):
        return excerpt(value, limit)
    if value is None or isinstance(value, (bool, int, float)):
        return value
    return None


class WorldCatalog:
    """The names a goal may use: robots, locations, component types and components of the world model.

    Built from a world model; with a `store`, `refresh()` folds the `world` stream's new events
    into it first, so a component or place the log gained since start-up is known (the API
    refreshes before every check).
    """

    def __init__(self, world: WorldModel, store: EventStore | None = None) -> None:
        self._world, self._store = world, store
        self._lock = threading.Lock()
        self._take(world)

    def _take(self, world: WorldModel) -> None:
        self.locations = frozenset(loc.name for loc in world.locations())
        self.components = {c.name: c.type for c in world.components()}
        self.component_types = frozenset(self.components.values())
        #: Components of each type the world holds (anywhere: a location, a robot, reserved or not).
        self.counts = dict(Counter(self.components.values()))
        rows = world.query("SELECT ?r WHERE { ?r a cora:Robot }")
        self.robots = frozenset(str(r["r"]).rsplit("#", 1)[-1] for r in rows)
        #: What the operator's screen shows of each component (Fig. 14), by code.
        self.facts = component_facts(world)
        self.location_kinds = {loc.name: loc.kind for loc in world.locations()}
        #: Where an order may put a component down: every location but the docking stations.
        self.destinations = frozenset(n for n, kind in self.location_kinds.items() if kind != DOCKING_STATION)
        self.coordinates = {loc.name: (loc.x, loc.y) for loc in world.locations()}

    def refresh(self) -> None:
        """Fold the world stream's events since the last look (nothing without a store)."""
        if self._store is None:
            return
        with self._lock:
            version = self._store.stream_version(WORLD_STREAM)
            if version <= self._version:
                return
            new = self._store.read_stream(WORLD_STREAM, self._version + 1)
            for r in new:
                if r.position > self._world.position:
                    self._world.apply(r.event, r.position)
            self._version = version
            self._take(self._world)

    _version: int = 0

    @classmethod
    def following(cls, store: EventStore) -> WorldCatalog:
        """The catalogue of the log's world now, kept up with it by `refresh()`: from the newest index
        checkpoint and the log after it, else the log from its start."""
        world = world_at(store)
        catalog = cls(world, store)
        catalog._version = store.stream_version(WORLD_STREAM)
        return catalog

    def goal_problems(self, goal: GoalIn) -> list[FieldProblem]:
        """Every unknown name in `goal`, each with the field it sits in."""
        out: list[FieldProblem] = []
        if goal.robot is not None and goal.robot not in self.robots:
            out.append(
                FieldProblem(
                    ("body", "robot"),
                    f"unknown robot {excerpt(goal.robot)!r} (known: {', '.join(sorted(self.robots))})",
                    goal.robot,
                )
            )
        seen: set[str] = set()
        named: dict[str, str] = {}  # component -> the order naming it first
        wanted: dict[str, int] = {}  # component type -> units the goal's orders want of it
        for i, order in enumerate(goal.orders):
            at = ("body", "orders", i)
            if order.order_id in seen:
                out.append(FieldProblem((*at, "order_id"), f"order id {order.order_id!r} repeats", order.order_id))
            seen.add(order.order_id)
            out.extend(self.order_problems(order, at))
            if order.component is not None:
                first = named.setdefault(order.component, order.order_id)
                if first != order.order_id:
                    out.append(
                        FieldProblem(
                            (*at, "component"),
                            f"component {order.component!r} is ordered by order {first!r} already",
                            order.component,
                        )
                    )
            units = 1 if order.component is not None else order.quantity
            total = wanted[order.component_type] = wanted.get(order.component_type, 0) + units
            held = self.counts.get(order.component_type)
            if held is not None and total > held:
                out.append(
                    FieldProblem(
                        (*at, "quantity"),
                        f"the goal wants {total} x {order.component_type!r}; the world holds {held}",
                        order.quantity,
                    )
                )
        return out

    def order_problems(self, order: OrderIn, at: tuple[str | int, ...] = ("body",)) -> list[FieldProblem]:
        """Every unknown name in one order, each with the field (under `at`) it sits in."""
        out: list[FieldProblem] = []
        if order.destination not in self.locations:
            out.append(
                FieldProblem(
                    (*at, "destination"),
                    f"unknown location {excerpt(order.destination)!r} (known: {', '.join(sorted(self.locations))})",
                    order.destination,
                )
            )
        elif order.destination not in self.destinations:
            out.append(FieldProblem((*at, "destination"), _docking(order.destination), order.destination))
        if order.component_type not in self.component_types:
            out.append(
                FieldProblem(
                    (*at, "component_type"),
                    f"unknown component type "
                    f"{excerpt(order.component_type)!r} (known: {', '.join(sorted(self.component_types))})",
                    order.component_type,
                )
            )
        if order.component is not None:
            kind = self.components.get(order.component)
            if kind is None:
                out.append(
                    FieldProblem((*at, "component"), f"unknown component {excerpt(order.component)!r}", order.component)
                )
            elif kind != order.component_type:
                out.append(
                    FieldProblem(
                        (*at, "component"),
                        f"component {order.component!r} is a {kind}, not a {order.component_type}",
                        order.component,
                    )
                )
        return out

    def answer_problems(self, answer: AnswerIn, options: list[str]) -> list[FieldProblem]:
        """What is missing or unknown in an operator's answer to a request offering `options`."""
        out: list[FieldProblem] = []
        if options and answer.action not in options:
            out.append(
                FieldProblem(
                    ("body", "action"),
                    f"this request offers {', '.join(options)}, not {answer.action!r}",
                    answer.action,
                )
            )
        if answer.action == "partial" and answer.quantity is None:
            out.append(FieldProblem(("body", "quantity"), "partial needs a quantity"))
        if answer.action == "change_destination":
            if answer.destination is None:
                out.append(FieldProblem(("body", "destination"), "change_destination needs a destination"))
            elif answer.destination not in self.locations:
                out.append(
                    FieldProblem(
                        ("body", "destination"), f"unknown location {excerpt(answer.destination)!r}", answer.destination
                    )
                )
            elif answer.destination not in self.destinations:
                out.append(FieldProblem(("body", "destination"), _docking(answer.destination), answer.destination))
        return out


def _docking(location: str) -> str:
    return f"{location!r} is a docking station: components are put down only where someone works"


#: Events that give a mission its robot, the last one standing.
_ASSIGNING = ("GoalAccepted", "TaskAssigned", "TaskReassigned")


@dataclass(frozen=True, slots=True)
class Acceptance:
    mission_id: str
    position: int
    created: bool
    robot: str = ""


class MissionExists(Exception):
    """The goal names a mission id that is taken (and is not a retry of the same request)."""


class IdempotencyConflict(Exception):
    """The Idempotency-Key was used before for a different goal."""


def accept_goal(
    store: EventStore,
    goal: GoalIn,
    policy: PolicyConfigured,
    idempotency_key: str | None = None,
    dispatcher: DispatchDesk | None = None,
) -> Acceptance:
    """Record the goal as a new mission; a repeated `idempotency_key` returns the first mission.

    A goal without a robot is recorded with robot "" and the dispatcher's TaskAssigned in the
    same batch (`dispatcher` is then required).
    """
    mission_id = goal.mission_id or f"m-{uuid.uuid4().hex[:12]}"
    orders = tuple(MissionOrder.from_payload(o.model_dump()).payload() for o in goal.orders)
    command_id = None if idempotency_key is None else f"goal:{idempotency_key}"
    stream = f"mission-{mission_id}"
    robot = goal.robot or ""
    # Only a retry can return positions written before: a given mission id needs the log's
    # end to tell a retry from the first call; a fresh random id tells it by the stream.
    before = store.last_position() if command_id and goal.mission_id else 0
    events: list = [policy, GoalAccepted(mission_id, robot, orders)]
    if goal.robot is None:
        if dispatcher is None:
            raise ValueError("a goal without a robot needs the dispatcher")
        events.append(dispatcher.assign(mission_id, orders))
    try:
        positions = store.append(stream, events, NO_STREAM, command_id, correlation_id=mission_id)
    except ConcurrencyError:
        raise MissionExists(mission_id) from None
    chosen = events[-1].robot
    if command_id is None:
        return Acceptance(mission_id, positions[1], True, chosen)
    (accepted,) = store.read_all(positions[1], 1, decode=False)
    if accepted.stream_id == stream and (goal.mission_id is None or positions[0] > before):
        return Acceptance(mission_id, accepted.position, True, chosen)
    # A retry: the positions are the first request's, and so is the mission.
    if (
        accepted.payload.get("robot") != robot
        or list(accepted.payload.get("orders", ())) != list(orders)
        or (goal.mission_id is not None and accepted.stream_id != stream)
    ):
        raise IdempotencyConflict(idempotency_key or "")
    first = store.read_stream(accepted.stream_id, decode=False)
    robot = next((r.payload["robot"] for r in reversed(first) if r.event_type in _ASSIGNING), robot)
    return Acceptance(accepted.stream_id.removeprefix("mission-"), accepted.position, False, robot)
