"""The HTTP API's response bodies as pydantic models, so the OpenAPI document says what each route returns.

Request bodies live with their checks in `goals.py`; this module only describes answers
(success bodies and the error shapes every route shares). It holds no logic.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

MissionState = Literal["accepted", "running", "halted", "completed", "aborted", "cancelled"]


class ErrorOut(BaseModel):
    """Any error but a validation error: what went wrong, in one sentence."""

    detail: str


class ProblemOut(BaseModel):
    """One field that is wrong: where (`loc`), why (`msg`), the kind (`type`), a short excerpt of the input."""

    loc: list[str | int]
    msg: str
    type: str
    input: Any = None


class ProblemsOut(BaseModel):
    """422: every field that is wrong."""

    detail: list[ProblemOut]


class GoalAcceptedOut(BaseModel):
    mission_id: str
    #: Log position of the GoalAccepted event.
    position: int
    #: False when an Idempotency-Key repeated an earlier request (nothing was written).
    created: bool
    url: str
    #: The robot that does it: the goal's, or the dispatcher's choice ("" while no robot can).
    robot: str = ""


class ServiceOut(BaseModel):
    """A robot's service state as recorded (RobotServiceChanged)."""

    robot: str
    in_service: bool
    #: Log position of the RobotServiceChanged event.
    position: int
    created: bool


class CommandOut(BaseModel):
    """A mission command recorded: its event type and log position."""

    mission_id: str
    event_type: str
    position: int
    #: False when an Idempotency-Key repeated an earlier request (nothing was written).
    created: bool


class OrderOut(BaseModel):
    order_id: str
    destination: str
    component_type: str
    component: str | None
    quantity: int
    priority: str
    time_constraint: str


class FailureOut(BaseModel):
    failure_id: str
    kind: str | None
    symptom: str | None
    task: list[str]


class RecoveryOut(BaseModel):
    failure_id: str
    strategy: str
    rule: str


class HelpRequestOut(BaseModel):
    request_id: str
    reason: str
    options: list[str]
    answered: bool
    #: Log position and sim time of the HelpRequested event.
    position: int | None = None
    sim_time: float | None = None
    #: The failure it follows (CallHelp), its kind, and the task that failed.
    failure_id: str | None = None
    failure_kind: str | None = None
    task: list[str] = []
    #: The order that task served (None when the mission has none open).
    order: OrderOut | None = None


class FleetRequestOut(HelpRequestOut):
    """A help request in the fleet's inbox (GET /operator/requests), with the fields of Fig. 14."""

    mission_id: str
    robot: str
    pending: bool
    #: The component's name (its label), its type and its code in the world model.
    component: str | None
    component_type: str | None
    code: str | None
    #: Where the component was to be loaded (or is expected), its shelf and parts per box (world model).
    location: str | None
    shelf: int | None
    parts_per_box: int | None
    #: The order's quantity and destination.
    quantity: int | None
    destination: str | None
    #: What the robot says, in one sentence.
    message: str
    #: Locations a change_destination answer may name.
    destinations: list[str]


class PoseOut(BaseModel):
    x: float | None
    y: float | None
    theta: float | None


class WaitingOut(BaseModel):
    """Who keeps a robot from going on: the robot holding the spot its move waits for (`spot`), or the
    robot or person in its way (`spot` null)."""

    kind: str
    name: str
    spot: str | None


class RobotOut(BaseModel):
    """A robot as the world's owner publishes it and the log's read model knows it."""

    robot: str
    pose: PoseOut | None
    v: float | None
    battery: float | None
    docked: bool | None
    localised: bool | None
    state: Literal["docked", "busy", "idle", "unknown"]
    action: str | None
    mission: str | None
    #: Who it waits for (traffic), null when nothing holds it up.
    waiting_for: WaitingOut | None = None
    status: str
    in_service: bool


class WorldOut(BaseModel):
    """The fleet's one world: its sim time, its pace (`max`: as fast as it goes) and its owner."""

    scenario: str | None
    sim_time: float | None
    pace: float | Literal["max"] | None
    owner: str | None
    robots: int


class MissionOut(BaseModel):
    """A mission as its stream tells it."""

    mission_id: str
    robot: str
    state: MissionState
    orders: list[OrderOut]
    delivered: list[str]
    plans: int
    failures: list[FailureOut]
    recoveries: list[RecoveryOut]
    help_requests: list[HelpRequestOut]
    reason: str | None
    #: Sim time the mission should be done by (PATCH /missions/{id}), None: none given.
    deadline: float | None = None
    events: int
    first_position: int | None
    last_position: int | None
    sim_duration: float | None


class RecordOut(BaseModel):
    """One event of the log with its envelope."""

    position: int
    stream_id: str
    stream_version: int
    event_type: str
    schema_version: int
    sim_time: float | None
    recorded_at: float
    metadata: dict[str, Any]
    payload: dict[str, Any]


class AnswerOut(BaseModel):
    request_id: str
    action: str
    #: Log position of the OperatorResponded event.
    position: int


class HealthOut(BaseModel):
    """Liveness: `ok`, or why not; other keys report the daemon's parts (the worker's state)."""

    model_config = ConfigDict(extra="allow")

    status: Literal["ok", "failed", "unavailable"]
    log_position: int | None = Field(default=None, description="Newest log position (when the log is reachable).")
    detail: str | None = None


#: Error responses by status, for a route's `responses=`.
def errors(*statuses: int) -> dict[int | str, dict[str, Any]]:
    """OpenAPI `responses` entries for these error statuses, with their body models; every route that reads
    or writes the log may also answer 503 (the database is away), so it is always declared."""
    statuses = tuple(dict.fromkeys((*statuses, 503)))
    described = {
        400: "Malformed request",
        401: "Missing or wrong bearer token (only when the daemon has a token)",
        404: "No such resource",
        409: "Conflict with what the log holds",
        413: "Request body over the size limit",
        415: "Unsupported content type",
        422: "A field is missing, malformed or names nothing the world model knows",
        503: "Unavailable for now; retry (see Retry-After when given)",
    }
    out: dict[int | str, dict[str, Any]] = {
        status: {"model": ProblemsOut if status == 422 else ErrorOut, "description": described[status]}
        for status in statuses
    }
    if 413 in out:
        # Refused by its Content-Length before the app reads it, the answer is Starlette's plain text.
        out[413]["content"] = {"text/plain": {"schema": {"type": "string"}}}
    return out


class LocationOut(BaseModel):
    name: str
    kind: str
    x: float
    y: float


class MapOut(BaseModel):
    """The scenario's map frame: the image, its size in pixels, metres per pixel, the lower-left corner."""

    image: str
    width: int
    height: int
    resolution: float
    origin: list[float]
    locations: list[LocationOut]


class CatalogLocationOut(BaseModel):
    name: str
    kind: str


class CatalogComponentOut(BaseModel):
    name: str
    type: str
    #: Where it is known (or expected) to be.
    location: str | None


class CatalogOut(BaseModel):
    """The world model's names a goal may use."""

    robots: list[str]
    locations: list[CatalogLocationOut]
    component_types: list[str]
    components: list[CatalogComponentOut]


class QueryExampleOut(BaseModel):
    name: str
    title: str
    query: str


class TimelineEntryOut(BaseModel):
    position: int
    sim_time: float | None
    recorded_at: float
    kind: str
    text: str


class TimelineOut(BaseModel):
    """A mission's audit: its steps in a sentence each, and how many behavior-tree ticks it ran."""

    ticks: int
    entries: list[TimelineEntryOut]
