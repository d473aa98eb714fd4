"""Event types: frozen dataclasses in a registry, JSON in and out, schema versions and upcasters.

An event is a fact in the past tense (`GoalAccepted`, `PlanProduced`). Its payload
holds only JSON values (str, int, float, bool, None, tuples/lists and dicts of
those); fields annotated as tuples come back as tuples, nested all the way down.
A payload's shape changes only through a new `schema_version` on the class plus
an upcaster from the old version; history is never rewritten.

This module knows nothing of the database: the store calls `encode_event` and
`decode_event`.
"""

from __future__ import annotations

import dataclasses
import json
import types
import typing
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar, TypeVar

from orchestrator.errors import EventDecodingError, EventEncodingError


@dataclass(frozen=True, slots=True)
class Event:
    """Base of every event type. Subclasses are frozen dataclasses registered with `register`."""

    event_type: ClassVar[str] = "Event"
    schema_version: ClassVar[int] = 1
    #: The last event of its stream: nothing may follow it there (a mission's outcome).
    ends_stream: ClassVar[bool] = False
    #: Enters the log from outside every decision (a goal, a policy, an order, an answer, what the
    #: world and the robots report): replay feeds it to the decisions, it never re-derives it.
    is_input: ClassVar[bool] = False


E = TypeVar("E", bound=type[Event])

Upcaster = Callable[[dict[str, Any]], dict[str, Any]]


@dataclass(frozen=True, slots=True)
class _EventClassInfo:
    cls: type[Event]
    field_names: tuple[str, ...]
    #: Builds an instance from a dict holding exactly the fields (None: use the class).
    build: Callable[[dict[str, Any]], Event] | None
    #: (field name, converter from the decoded JSON list) for tuple-typed fields.
    tuple_fields: tuple[tuple[str, Callable[[list], tuple]], ...]


_REGISTRY: dict[str, _EventClassInfo] = {}
# One encoder for every append: json.dumps with options builds a new encoder per call.
_encode_json = json.JSONEncoder(allow_nan=False, separators=(",", ":"), check_circular=False).encode
_UPCASTERS: dict[tuple[str, int], Upcaster] = {}


def _tuple_converter(annotation: Any) -> Callable[[list], tuple] | None:
    """How to turn a decoded JSON list back into the field's tuple type (None: not a tuple)."""
    origin = typing.get_origin(annotation)
    if origin in (typing.Union, types.UnionType):
        for arg in typing.get_args(annotation):
            converter = _tuple_converter(arg)
            if converter is not None:
                return converter
        return None
    if annotation is tuple:
        return _tuplify
    if origin is not tuple:
        return None
    args = [a for a in typing.get_args(annotation) if a is not Ellipsis]
    if any(_tuple_converter(a) is not None or a is Any for a in args):
        return _tuplify
    return tuple


def register(cls: E) -> E:
    """Register an event class under its class name (or its `event_type` if it sets one)."""
    if not dataclasses.is_dataclass(cls) or not cls.__dataclass_params__.frozen:  # type: ignore[attr-defined]
        raise TypeError(f"{cls.__name__} must be a frozen dataclass")
    name = cls.__dict__.get("event_type", cls.__name__)
    if name == "Event":
        name = cls.__name__
    cls.event_type = name
    if name in _REGISTRY and _REGISTRY[name].cls is not cls:
        raise TypeError(f"event type {name!r} is registered twice")
    hints = typing.get_type_hints(cls)
    fields = dataclasses.fields(cls)
    converters = ((f.name, _tuple_converter(hints.get(f.name))) for f in fields)
    field_names = tuple(f.name for f in fields)
    _REGISTRY[name] = _EventClassInfo(
        cls=cls,
        field_names=field_names,
        build=_slot_builder(cls, field_names),
        tuple_fields=tuple((n, c) for n, c in converters if c is not None),
    )
    return cls


def _slot_builder(cls: type[Event], names: tuple[str, ...]) -> Callable[[dict[str, Any]], Event] | None:
    """A constructor for reading the log: sets the slots directly, skipping the frozen
    dataclass's per-field `object.__setattr__` (about 1 µs an event). Only for payloads
    that hold exactly the fields; anything else goes through the class itself."""
    if "__post_init__" in cls.__dict__ or not all(
        isinstance(cls.__dict__.get(n), types.MemberDescriptorType) for n in names
    ):
        return None
    setters = tuple((n, cls.__dict__[n].__set__) for n in names)
    count = len(names)
    new = object.__new__

    def build(payload: dict[str, Any]) -> Event:
        if len(payload) != count:
            return cls(**payload)
        obj = new(cls)
        try:
            for name, set_slot in setters:
                set_slot(obj, payload[name])
        except KeyError:
            return cls(**payload)
        return obj

    return build


def upcaster(event_type: str, from_version: int) -> Callable[[Upcaster], Upcaster]:
    """Register a function turning a payload of `from_version` into one of `from_version + 1`."""

    def decorate(fn: Upcaster) -> Upcaster:
        key = (event_type, from_version)
        if key in _UPCASTERS:
            raise TypeError(f"upcaster for {event_type} v{from_version} is registered twice")
        _UPCASTERS[key] = fn
        return fn

    return decorate


def event_class(event_type: str) -> type[Event] | None:
    """The registered class for an event type name, or None."""
    info = _REGISTRY.get(event_type)
    return info.cls if info else None


def input_event_types() -> frozenset[str]:
    """Names of the event types that are inputs (`Event.is_input`)."""
    return frozenset(name for name, info in _REGISTRY.items() if info.cls.is_input)


def end_event_types() -> frozenset[str]:
    """Names of the event types that end their stream (`Event.ends_stream`)."""
    return frozenset(name for name, info in _REGISTRY.items() if info.cls.ends_stream)


def registered_event_types() -> list[str]:
    """Names of all registered event types, sorted."""
    return sorted(_REGISTRY)


def event_payload(event: Event) -> dict[str, Any]:
    """The event's fields as a plain dict (tuples stay tuples; json encodes them as arrays)."""
    info = _REGISTRY.get(getattr(type(event), "event_type", ""))
    if info is None or info.cls is not type(event):
        raise EventEncodingError(f"{type(event).__name__} is not a registered event type")
    return {name: getattr(event, name) for name in info.field_names}


def encode_event(event: Event) -> tuple[str, int, str]:
    """Event type, schema version and JSON text of the payload.

    Raises EventEncodingError naming the field when a value is not JSON-serialisable.
    """
    payload = event_payload(event)
    try:
        text = _encode_json(payload)
    except (TypeError, ValueError) as exc:
        culprit = _first_unserialisable_field(payload)
        raise EventEncodingError(
            f"{type(event).event_type}: field {culprit!r} is not JSON-serialisable ({exc})"
        ) from None
    return type(event).event_type, type(event).schema_version, text


def _first_unserialisable_field(payload: Mapping[str, Any]) -> str:
    for name, value in payload.items():
        try:
            json.dumps(value, allow_nan=False)
        except (TypeError, ValueError):
            return name
    return "?"


def _tuplify(value: Any) -> Any:
    if isinstance(value, list):
        return tuple(_tuplify(v) for v in value)
    return value


def current_decoders() -> dict[str, tuple[Callable[[dict[str, Any]], Event], int, tuple]]:
    """event_type -> (builder, current schema version, tuple-field converters), for fast readers.

    A reader may call the builder on the payload itself (after converting tuple fields)
    when the stored schema version is the current one; anything else, and any
    TypeError, goes through `decode_event`, which names the position.
    """
    return {name: (i.build or _as_kwargs(i.cls), i.cls.schema_version, i.tuple_fields) for name, i in _REGISTRY.items()}


def _as_kwargs(cls: type[Event]) -> Callable[[dict[str, Any]], Event]:
    return lambda payload: cls(**payload)


def decode_event(event_type: str, schema_version: int, payload: dict[str, Any], position: int) -> Event:
    """Build the event object from a stored payload, upcasting older schema versions.

    Raises EventDecodingError naming the position for an unknown type or version.
    """
    info = _REGISTRY.get(event_type)
    if info is None:
        raise EventDecodingError(position, f"unknown event type {event_type!r}")
    cls = info.cls
    if schema_version != cls.schema_version:
        payload = _upcast(event_type, schema_version, cls.schema_version, payload, position)
    try:
        if info.tuple_fields:
            payload = dict(payload)
            for name, convert in info.tuple_fields:
                value = payload.get(name)
                if type(value) is list:
                    payload[name] = convert(value)
        return cls(**payload)
    except TypeError as exc:
        raise EventDecodingError(position, f"payload does not fit {event_type} v{cls.schema_version}: {exc}") from None


def _upcast(event_type: str, version: int, target: int, payload: dict[str, Any], position: int) -> dict[str, Any]:
    if version > target:
        raise EventDecodingError(
            position,
            f"{event_type} schema version {version} is newer than this code knows (v{target})",
        )
    while version < target:
        step = _UPCASTERS.get((event_type, version))
        if step is None:
            raise EventDecodingError(position, f"no upcaster for {event_type} from schema version {version}")
        payload = step(dict(payload))
        version += 1
    return payload


# ---------------------------------------------------------------------------
# The event catalogue. Streams: `mission-<id>`, `robot-<id>`, `world`, `system`.
# Sim time lives in the envelope, not in the payloads.
# ---------------------------------------------------------------------------

# -- system -----------------------------------------------------------------


@register
@dataclass(frozen=True, slots=True)
class PolicyConfigured(Event):
    """The retry and recovery policy in force from this point on (main tree of Fig. 2).

    Schema v2 added `help_timeout` (v1 events are upcast with the default); v3 added
    `battery_reserve`, `deadline_margin` and `high_priority_classes` (v2 events are upcast
    with the defaults); v4 added `max_sim_time`, so a replay knows the limit the mission ran
    under (v3 events are upcast with 1800 s, the only limit there was).
    """

    is_input = True
    schema_version = 4
    name: str = "default"
    planning_attempts: int = 3
    replanning_attempts: int = 3
    global_recovery_attempts: int = 2
    action_retry_attempts: int = 1
    tick_period: float = 0.1
    #: Sim seconds RepeatLastAction waits before repeating (a temporary issue may pass).
    repeat_delay: float = 2.0
    #: Sim seconds a CallHelp request waits for a human before it counts as unanswered.
    help_timeout: float = 600.0
    #: Battery fraction a plan must leave at its end; a plan needing more is infeasible (LowBattery).
    battery_reserve: float = 0.05
    #: Sim seconds of slack before an order's deadline under which its schedule is TightSchedule.
    deadline_margin: float = 120.0
    #: Order classes that are HighPriority (any other class is LowPriority).
    high_priority_classes: tuple[str, ...] = ("urgent",)
    #: Sim seconds the mission may run from its first tick before it is aborted.
    max_sim_time: float = 1800.0


@upcaster("PolicyConfigured", 1)
def _policy_v1(payload: dict) -> dict:
    return {**payload, "help_timeout": 600.0}


@upcaster("PolicyConfigured", 2)
def _policy_v2(payload: dict) -> dict:
    return {**payload, "battery_reserve": 0.05, "deadline_margin": 120.0, "high_priority_classes": ["urgent"]}


@upcaster("PolicyConfigured", 3)
def _policy_v3(payload: dict) -> dict:
    return {**payload, "max_sim_time": 1800.0}


@register
@dataclass(frozen=True, slots=True)
class WorkerStarted(Event):
    worker_id: str
    host: str = ""
    pid: int = 0


@register
@dataclass(frozen=True, slots=True)
class WorkerHeartbeat(Event):
    worker_id: str
    missions: tuple[str, ...] = ()


@register
@dataclass(frozen=True, slots=True)
class WorkerStopped(Event):
    worker_id: str
    reason: str = "shutdown"


@register
@dataclass(frozen=True, slots=True)
class LeaseTaken(Event):
    """A worker took a lease (`mission:<id>`, `projector`) at a new fencing epoch, from `previous_holder`."""

    lease: str
    worker_id: str
    epoch: int
    previous_holder: str | None = None


# -- world ------------------------------------------------------------------


@register
@dataclass(frozen=True, slots=True)
class WorldLoaded(Event):
    """A world model (Turtle text) became the initial state of the `world` stream."""

    is_input = True
    name: str
    turtle: str
    digest: str


@register
@dataclass(frozen=True, slots=True)
class ObservationRecorded(Event):
    """A sensor or simulator observation (pose, battery, inventory seen, ...)."""

    is_input = True
    source: str
    kind: str
    data: dict[str, Any] = field(default_factory=dict)


@register
@dataclass(frozen=True, slots=True)
class InventoryChanged(Event):
    """A component arrived at or left a location."""

    is_input = True
    component: str
    component_type: str
    location: str | None
    previous_location: str | None = None


@register
@dataclass(frozen=True, slots=True)
class RobotStatusChanged(Event):
    """The agent status of a robot (CandidateForMission / NonCandidateForMission)."""

    robot: str
    status: str
    reason: str = ""


@register
@dataclass(frozen=True, slots=True)
class ComponentsReserved(Event):
    """The components a mission's current plan will load, held for it so no other mission plans for them.

    Each replaces the mission's earlier reservation; an empty `components` releases it (the mission ended).
    """

    mission_id: str
    components: tuple[str, ...] = ()


@register
@dataclass(frozen=True, slots=True)
class OperatorResponded(Event):
    """A human answered a request (Fig. 14: confirm, partial quantity, change destination, abort)."""

    is_input = True
    request_id: str
    action: str
    operator: str = "operator"
    quantity: int | None = None
    destination: str | None = None
    note: str = ""


@register
@dataclass(frozen=True, slots=True)
class RobotServiceChanged(Event):
    """An operator took a robot out of service or returned it (`POST /robots/{id}/service`): an
    out-of-service robot gets no work, and the work it holds is re-assigned. `answers`: the robot's
    `reboot` help requests a return to service answers."""

    is_input = True
    robot: str
    in_service: bool
    operator: str = "operator"
    reason: str = ""
    answers: tuple[str, ...] = ()


# -- missions ---------------------------------------------------------------


@register
@dataclass(frozen=True, slots=True)
class GoalAccepted(Event):
    """A goal became a mission. `orders` are dicts with order_id, component_type, destination,
    quantity, priority, time_constraint (and optionally component)."""

    is_input = True
    mission_id: str
    robot: str
    orders: tuple[dict[str, Any], ...]


@register
@dataclass(frozen=True, slots=True)
class OrderAdded(Event):
    """A new order joined a running mission (case study 4.2)."""

    is_input = True
    mission_id: str
    order: dict[str, Any]


@register
@dataclass(frozen=True, slots=True)
class OrderWithdrawn(Event):
    """An order of a running mission no longer wanted (its client cancelled it); the plan is made
    anew without it, and a failure of a task that served only it is an IrrelevantFailure."""

    is_input = True
    mission_id: str
    order_id: str
    reason: str = ""


@register
@dataclass(frozen=True, slots=True)
class TaskAssigned(Event):
    """The dispatcher gave a goal named without a robot to `robot` ("" when every robot was excluded).

    `candidates`: every robot's travel, queued work, cost and exclusion reason (`dispatch.assign`);
    `inputs_through`: the log position the decision read to; `policy`: the dispatch policy used.
    Replay re-derives it from the log through `inputs_through` and the goal (`dispatch.verify`).
    """

    mission_id: str
    robot: str
    candidates: tuple[dict[str, Any], ...]
    inputs_through: int
    policy: dict[str, Any] = field(default_factory=dict)


@register
@dataclass(frozen=True, slots=True)
class TaskReassigned(Event):
    """A mission not yet started moved from `previous_robot` (out of service, battery below the
    threshold, or "" unassigned) to `robot`, for `reason`; fields as `TaskAssigned`."""

    mission_id: str
    previous_robot: str
    robot: str
    reason: str
    candidates: tuple[dict[str, Any], ...]
    inputs_through: int
    policy: dict[str, Any] = field(default_factory=dict)


@register
@dataclass(frozen=True, slots=True)
class CancellationRequested(Event):
    """An operator cancelled the mission (`POST /missions/{id}/cancel`): it drops its open orders, halts
    what runs, sends the robot back to its dock and ends with MissionCancelled."""

    is_input = True
    mission_id: str
    operator: str = "operator"
    reason: str = ""


@register
@dataclass(frozen=True, slots=True)
class PlanSubmitted(Event):
    """A person wrote the mission's next plan (`POST /missions/{id}/plan`, Fig. 3), checked against the world
    when it was taken; the mission checks it again and dispatches it (PlanProduced by the planner "human")."""

    is_input = True
    mission_id: str
    actions: tuple[tuple[str, ...], ...]
    text: str
    author: str = "operator"


@register
@dataclass(frozen=True, slots=True)
class MissionUpdated(Event):
    """An operator changed the mission's priority or deadline (`PATCH /missions/{id}`); None: unchanged.
    `deadline` is a sim time (s); the new priority holds for every open order."""

    is_input = True
    mission_id: str
    priority: str | None = None
    deadline: float | None = None
    operator: str = "operator"


@register
@dataclass(frozen=True, slots=True)
class PlanProduced(Event):
    """A planner's plan. `actions` are (name, arg, ...) tuples in plan order."""

    mission_id: str
    plan_id: str
    actions: tuple[tuple[str, ...], ...]
    cost: float
    planner: str
    planner_version: str
    wall_time: float
    input_hash: str
    problem: str = ""


@register
@dataclass(frozen=True, slots=True)
class PlanNotFound(Event):
    mission_id: str
    planner: str
    reason: str
    input_hash: str
    wall_time: float = 0.0


@register
@dataclass(frozen=True, slots=True)
class PlanningTimedOut(Event):
    mission_id: str
    planner: str
    time_limit: float
    input_hash: str


@register
@dataclass(frozen=True, slots=True)
class PlannerCrashed(Event):
    mission_id: str
    planner: str
    exit_code: int
    detail: str
    input_hash: str


@register
@dataclass(frozen=True, slots=True)
class TreeDispatched(Event):
    """The BT XML of a plan went to the agent."""

    mission_id: str
    plan_id: str
    tree_xml: str


@register
@dataclass(frozen=True, slots=True)
class TreeTicked(Event):
    """A tick that changed node statuses, decided something or took in an input; the `idle_ticks`
    ticks before it did none of these.

    `transitions` are (node path, from status, to status). `inputs_through` is the log
    position up to which the mission had taken in its inputs when it ticked, so a fold of
    the log re-runs exactly this tick (schema v2; v1 events are upcast with 0).
    """

    schema_version = 2
    mission_id: str
    tick: int
    idle_ticks: int
    transitions: tuple[tuple[str, str, str], ...]
    inputs_through: int = 0


@upcaster("TreeTicked", 1)
def _tree_ticked_v1(payload: dict) -> dict:
    """v1 ticks came from a runner that fed inputs by sim time, not position."""
    return {**payload, "inputs_through": 0}


@register
@dataclass(frozen=True, slots=True)
class ActionStarted(Event):
    """The mission starts an action on its robot: the command the world (simulator or bridge) acts on.

    `args` are the port values in port order; `action_id` names the action in the log
    (`<mission>/a<n>`) for the robot's reports (schema v2; v1 events are upcast with "").
    """

    schema_version = 2
    mission_id: str
    robot: str
    action: str
    args: tuple[str, ...]
    action_id: str = ""


@upcaster("ActionStarted", 1)
def _action_started_v1(payload: dict) -> dict:
    """v1 actions were started on an in-process simulator, not named in the log."""
    return {**payload, "action_id": ""}


@register
@dataclass(frozen=True, slots=True)
class ActionFinished(Event):
    """The mission saw its action end; `failure_kind` names a class of the failure taxonomy.

    HALTED with the detail `vocabulary.HALTED_BY_MISSION` is the mission halting it, which the
    world reads as a cancel. Schema v2 added `action_id` (v1 events are upcast with "").
    """

    schema_version = 2
    mission_id: str
    robot: str
    action: str
    args: tuple[str, ...]
    status: str
    failure_kind: str | None = None
    detail: str = ""
    action_id: str = ""


@upcaster("ActionFinished", 1)
def _action_finished_v1(payload: dict) -> dict:
    return {**payload, "action_id": ""}


# -- what the robots report (the world host or a robot bridge writes these) -------------


@register
@dataclass(frozen=True, slots=True)
class ActionAccepted(Event):
    """The robot took up a commanded action (ActionStarted `action_id`) at this sim time."""

    is_input = True
    robot: str
    mission_id: str
    action_id: str


@register
@dataclass(frozen=True, slots=True)
class ActionEnded(Event):
    """The robot's report of how a commanded action ended: SUCCESS, FAILURE (a taxonomy class in
    `failure_kind`) or HALTED; `data` holds what it produced (components loaded, ...)."""

    is_input = True
    robot: str
    mission_id: str
    action_id: str
    status: str
    failure_kind: str | None = None
    detail: str = ""
    data: dict[str, Any] = field(default_factory=dict)


@register
@dataclass(frozen=True, slots=True)
class VdaMessageSent(Event):
    """A robot bridge sent a VDA 5050 `topic` message (an order or instantActions) for the command
    `action_id`: what a new bridge reads to go on with the same orderId and not send an action twice."""

    is_input = True
    robot: str
    topic: str
    action_id: str
    message: dict[str, Any] = field(default_factory=dict)


# -- the world's simulation (stream `simulation`) -----------------------------------------


@register
@dataclass(frozen=True, slots=True)
class WorldStarted(Event):
    """The fleet's one simulation starts, or continues from the snapshot at `restored_from`.

    `pace`: sim seconds per wall second (0: as fast as it goes). `numerics` is the numeric
    stack that runs it (`orchestrator.fmath.numeric_stack`).
    """

    is_input = True
    scenario: str
    seed: int
    pace: float
    numerics: dict[str, str] = field(default_factory=dict)
    host: str = ""
    restored_from: int | None = None


@register
@dataclass(frozen=True, slots=True)
class WorldSnapshot(Event):
    """The simulator's full state (`sim.fleet.Fleet.snapshot`) at this sim time; `through` is the log
    position whose commands it had taken up. A new world owner restores the latest one."""

    is_input = True
    scenario: str
    seed: int
    through: int
    state: dict[str, Any] = field(default_factory=dict)


@register
@dataclass(frozen=True, slots=True)
class FailureDetected(Event):
    mission_id: str
    failure_id: str
    source: str
    task: tuple[str, ...]
    symptom: str
    failure_kind: str | None = None
    detail: str = ""


@register
@dataclass(frozen=True, slots=True)
class FailureDiagnosed(Event):
    """The failure classified in the ontology with the context of Table 1."""

    mission_id: str
    failure_id: str
    failure_class: str
    taxonomy: tuple[str, ...]
    narrative: str
    priority: str
    time_constraint: str
    resources: str


@register
@dataclass(frozen=True, slots=True)
class RecoveryDecided(Event):
    """The recovery strategy chosen and the rule that fired; `details` carries candidates etc."""

    mission_id: str
    failure_id: str
    strategy: str
    rule: str
    excluded_strategies: tuple[str, ...] = ()
    details: dict[str, Any] = field(default_factory=dict)


@register
@dataclass(frozen=True, slots=True)
class PlanAdapted(Event):
    """ocra:PlanAdaptation: a new plan replaced the old one (ocra:BetterPlan between them)."""

    mission_id: str
    old_plan_id: str
    new_plan_id: str
    failure_id: str
    reason: str = ""


@register
@dataclass(frozen=True, slots=True)
class HelpRequested(Event):
    mission_id: str
    request_id: str
    reason: str
    options: tuple[str, ...] = ()


@register
@dataclass(frozen=True, slots=True)
class HelpTimedOut(Event):
    """No human answered help request `request_id` within the policy's `help_timeout`: it is closed
    unanswered and the mission carries on without it."""

    mission_id: str
    request_id: str
    waited: float


@register
@dataclass(frozen=True, slots=True)
class GlobalRecoveryPerformed(Event):
    mission_id: str
    robot: str
    action: str
    attempt: int
    status: str


@register
@dataclass(frozen=True, slots=True)
class MissionCompleted(Event):
    ends_stream = True
    mission_id: str
    delivered: tuple[str, ...] = ()


@register
@dataclass(frozen=True, slots=True)
class MissionAborted(Event):
    ends_stream = True
    mission_id: str
    reason: str


@register
@dataclass(frozen=True, slots=True)
class MissionCancelled(Event):
    """The mission ended because an operator cancelled it, its robot back at the dock; `delivered`: the
    orders it had delivered before."""

    ends_stream = True
    mission_id: str
    reason: str
    delivered: tuple[str, ...] = ()


@register
@dataclass(frozen=True, slots=True)
class MissionHalted(Event):
    """The mission's tree was halted between ticks (its worker stopped); it stays unfinished, to be resumed."""

    mission_id: str
    worker_id: str
    reason: str = "shutdown"


# -- replay area --------------------------------------------------------------


@register
@dataclass(frozen=True, slots=True)
class SimulationStarted(Event):
    """A mission runs in the deterministic simulator: what re-creates the run (resume, what-if replay).

    `world_position`: the simulation starts where the log's world model has robots and
    components at that position (`orchestrator.mission.simulation`); None: as the scenario
    file says (the case studies). Schema v2 added it; v1 events are upcast with None.
    `numerics`: the numeric stack that ran it (`orchestrator.fmath.numeric_stack`: Python, numpy,
    scipy, osqp, platform), so a re-run that diverges can say first when the stack differs.
    Schema v3 added it; older events are upcast with {}.
    """

    is_input = True
    schema_version = 3
    mission_id: str
    scenario: str
    seed: int
    max_sim_time: float = 1800.0
    world_position: int | None = None
    numerics: dict[str, str] = field(default_factory=dict)


@upcaster("SimulationStarted", 1)
def _simulation_started_v1(payload: dict) -> dict:
    """v1 had no world position: those simulations started as the scenario file says."""
    return {**payload, "world_position": None}


@upcaster("SimulationStarted", 2)
def _simulation_started_v2(payload: dict) -> dict:
    """v2 did not record the numeric stack."""
    return {**payload, "numerics": {}}
