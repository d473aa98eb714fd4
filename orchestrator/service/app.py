"""The HTTP API of the daemon (FastAPI): goals, missions, the live event stream, operator answers, SPARQL.

`create_app(service)` builds the app over a `ServiceState` (store, board, world
catalogue, policy, metrics); it starts no threads and opens nothing. Errors map
to statuses here: unknown names 422 (naming the field), unknown mission or
request 404, a second answer or a taken mission id 409, a missing token 401, a
body over the limit 413. Input never causes a 500: JSON is decoded strictly
(orjson: no lone surrogates, no NaN, no integer past 64 bits), models are strict
(`true` is no integer), every integer and string is bounded, and an error echoes at
most a short excerpt of the input. Every route declares its statuses and bodies
in the OpenAPI document (`openapi.py`).
"""

from __future__ import annotations

import json
import threading
from collections.abc import Callable, Coroutine
from dataclasses import dataclass, field
from typing import Annotated, Any, Literal

import orjson
from fastapi import FastAPI, Header, Path, Query, Request
from fastapi.exception_handlers import http_exception_handler
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, PlainTextResponse, Response, StreamingResponse
from fastapi.routing import APIRoute
from prometheus_client import CONTENT_TYPE_LATEST, CollectorRegistry, generate_latest
from starlette.concurrency import iterate_in_threadpool, run_in_threadpool
from starlette.exceptions import HTTPException as StarletteHTTPException

from orchestrator.dispatch.desk import DispatchDesk
from orchestrator.errors import OrchestratorError, StoreUnavailable
from orchestrator.events import (
    CancellationRequested,
    MissionUpdated,
    OperatorResponded,
    OrderAdded,
    PlanSubmitted,
    PolicyConfigured,
    RobotServiceChanged,
)
from orchestrator.knowledge.endpoint import QueryRunner, answer_sparql
from orchestrator.mission.state import MissionOrder
from orchestrator.planning.written import check_written_plan
from orchestrator.runtime.fleet_index import current_book
from orchestrator.service.answers import RequestClosed, RequestNotFound, answer_request, request_state
from orchestrator.service.console import install_console
from orchestrator.service.fleet_views import FleetViews, live_frames
from orchestrator.service.goals import (
    IDEMPOTENCY_KEY,
    IDEMPOTENCY_KEY_LENGTH,
    AnswerIn,
    CancelIn,
    FieldProblem,
    GoalIn,
    IdempotencyConflict,
    MissionExists,
    MissionPatchIn,
    OrderIn,
    PlanIn,
    ServiceIn,
    WorldCatalog,
    accept_goal,
    input_excerpt,
)
from orchestrator.service.guards import MAX_BODY_BYTES, OPEN_PATHS, OPEN_PREFIXES, BearerToken, add_guards
from orchestrator.service.inbox import request_card
from orchestrator.service.mission_commands import (
    CommandReused,
    MissionNotFound,
    MissionStateConflict,
    change_service,
    mission_command,
    open_reboot_requests,
    written_plan_world,
)
from orchestrator.service.openapi import install_openapi
from orchestrator.service.schemas import (
    AnswerOut,
    CommandOut,
    FleetRequestOut,
    GoalAcceptedOut,
    HealthOut,
    MissionOut,
    MissionState,
    RecordOut,
    RobotOut,
    ServiceOut,
    WorldOut,
    errors,
)
from orchestrator.service.views import ENDED, MissionBoard, fold_mission
from orchestrator.store import EventStore, RecordedEvent
from orchestrator.vocabulary import REBOOT

#: Largest log position or stream version (the store's BIGINT); larger numbers are 422.
MAX_POSITION = 2**63 - 1
#: Seconds a client is told to wait (`Retry-After`) while the log is unavailable.
RETRY_AFTER_SECONDS = 2
#: Longest mission id a path may name: the stream id `mission-<id>` fits the log's column (200).
MISSION_ID_LENGTH = 192
#: Longest help request id: the command id `answer-<id>` fits the log's column (200).
REQUEST_ID_LENGTH = 128
#: Which help requests GET /operator/requests lists.
RequestState = Literal["pending", "answered", "all"]
#: Longest robot name a path may name (its stream id `robot-<name>` fits the log's column).
ROBOT_NAME_LENGTH = 192

__all__ = ["OPEN_PATHS", "OPEN_PREFIXES", "BearerToken", "ServiceState", "create_app", "record_json"]


@dataclass
class ServiceState:
    """What the API works with; built by `server.Daemon`."""

    store: EventStore
    board: MissionBoard
    catalog: WorldCatalog
    policy: PolicyConfigured
    registry: CollectorRegistry
    stop: threading.Event
    token: str = ""
    sparql: QueryRunner | None = None
    health: dict[str, Any] = field(default_factory=dict)
    #: Origins a browser may call the API from (CORS); empty: none but the API's own.
    cors_origins: tuple[str, ...] = ()
    max_body_bytes: int = MAX_BODY_BYTES
    fleet: FleetViews | None = None
    #: Chooses the robot of a goal named without one (made over `store` when not given).
    dispatcher: DispatchDesk | None = None


class _EitherSet:
    """Set when either event is: a stream ends on client disconnect or daemon shutdown."""

    def __init__(self, a: threading.Event, b: threading.Event) -> None:
        self.a, self.b = a, b

    def is_set(self) -> bool:
        return self.a.is_set() or self.b.is_set()


class _StrictJSONRequest(Request):
    async def json(self) -> Any:
        if not hasattr(self, "_json"):
            # orjson refuses what json.loads lets through into the log: lone surrogates
            # ("\ud800" cannot be stored as UTF-8), NaN and Infinity, integers past 64 bits.
            self._json = orjson.loads(await self.body())
        return self._json


class StrictJSONRoute(APIRoute):
    """A route whose JSON body is decoded by orjson (its JSONDecodeError is json's: FastAPI makes it a 422)."""

    def get_route_handler(self) -> Callable[[Request], Coroutine[Any, Any, Response]]:
        handler = super().get_route_handler()

        async def strict(request: Request) -> Response:
            return await handler(_StrictJSONRequest(request.scope, request.receive))

        return strict


class EventStreamResponse(StreamingResponse):
    media_type = "text/event-stream"


def record_json(r: RecordedEvent) -> dict[str, Any]:
    return {
        "position": r.position,
        "stream_id": r.stream_id,
        "stream_version": r.stream_version,
        "event_type": r.event_type,
        "schema_version": r.schema_version,
        "sim_time": r.sim_time,
        "recorded_at": r.recorded_at,
        "metadata": r.metadata,
        "payload": r.payload,
    }


def _problems(problems: list[FieldProblem]) -> JSONResponse:
    return JSONResponse({"detail": [p.as_json() for p in problems]}, status_code=422)


def _error(status: int, message: str) -> JSONResponse:
    return JSONResponse({"detail": message}, status_code=status)


def _quoted(name: str, limit: int = 64) -> str:
    return repr(name if len(name) <= limit else name[: limit - 3] + "...")


async def _validation_failed(_request: Request, exc: RequestValidationError) -> JSONResponse:
    """FastAPI's 422, with at most an excerpt of each offending input (never the whole body)."""
    detail = [
        {
            "loc": list(e.get("loc", ())),
            "msg": str(e.get("msg", "invalid")),
            "type": str(e.get("type", "value_error")),
            "input": input_excerpt(e.get("input")),
        }
        for e in exc.errors()[:20]
    ]
    return JSONResponse({"detail": detail}, status_code=422)


async def _store_unavailable(_request: Request, exc: StoreUnavailable) -> JSONResponse:
    """The log is away for now (an outage, retried and never anyone's fault): 503 and when to try again."""
    return JSONResponse(
        {"detail": f"the event log is unavailable for now; retry: {input_excerpt(str(exc), 200)}"},
        status_code=503,
        headers={"Retry-After": str(RETRY_AFTER_SECONDS)},
    )


async def _http_error(request: Request, exc: StarletteHTTPException) -> Response:
    """FastAPI's answer, but a 405's Allow lists the methods of every route of the path (GET and PATCH
    /missions/{id} are two routes; Starlette names only the first it tried)."""
    if exc.status_code != 405:
        return await http_exception_handler(request, exc)
    path = request.url.path
    methods: set[str] = set()
    for route in request.app.router.routes:
        regex, allowed = getattr(route, "path_regex", None), getattr(route, "methods", None)
        if regex is not None and allowed and regex.match(path):
            methods |= set(allowed)
    return JSONResponse(
        {"detail": "Method Not Allowed"}, status_code=405, headers={"Allow": ", ".join(sorted(methods))}
    )


def create_app(service: ServiceState) -> FastAPI:
    """The API over `service` (see module docstring); OpenAPI at /openapi.json, docs at /docs."""
    app = FastAPI(
        title="amrorch",
        version="1",
        summary="Orchestrate AMR missions over an event log.",
        max_body_size=service.max_body_bytes,
    )
    app.router.route_class = StrictJSONRoute
    app.add_exception_handler(RequestValidationError, _validation_failed)  # type: ignore[arg-type]
    app.add_exception_handler(StoreUnavailable, _store_unavailable)  # type: ignore[arg-type]
    app.add_exception_handler(StarletteHTTPException, _http_error)  # type: ignore[arg-type]
    add_guards(app, token=service.token, cors_origins=service.cors_origins, max_body_bytes=None)
    store, board = service.store, service.board
    guarded = (401,) if service.token else ()
    if service.dispatcher is None:
        service.dispatcher = DispatchDesk(store, start=lambda policy: current_book(store, policy))
    dispatcher = service.dispatcher

    @app.post(
        "/goals",
        status_code=201,
        response_model=GoalAcceptedOut,
        responses={
            200: {
                "model": GoalAcceptedOut,
                "description": "A repeated Idempotency-Key: the first request's mission; nothing was written",
            },
            **errors(*guarded, 409, 413, 422),
        },
    )
    def post_goal(
        goal: GoalIn,
        idempotency_key: Annotated[
            str | None, Header(min_length=1, max_length=IDEMPOTENCY_KEY_LENGTH, pattern=IDEMPOTENCY_KEY)
        ] = None,
    ):
        """Accept a goal as a new mission; a repeated Idempotency-Key returns the first (200). Without a
        `robot` the fleet chooses (TaskAssigned: every candidate's cost and exclusion reason)."""
        service.catalog.refresh()
        problems = service.catalog.goal_problems(goal)
        if problems:
            return _problems(problems)
        try:
            accepted = accept_goal(store, goal, service.policy, idempotency_key, dispatcher)
        except MissionExists as exc:
            return _error(409, f"mission {_quoted(exc.args[0])} exists already")
        except IdempotencyConflict:
            return _error(409, "this Idempotency-Key was used for a different goal")
        body = {
            "mission_id": accepted.mission_id,
            "position": accepted.position,
            "created": accepted.created,
            "url": f"/missions/{accepted.mission_id}",
            "robot": accepted.robot,
        }
        return JSONResponse(body, status_code=201 if accepted.created else 200, headers={"Location": body["url"]})

    @app.get("/missions", response_model=list[MissionOut], responses=errors(*guarded, 422))
    def list_missions(
        state: MissionState | None = None,
        offset: Annotated[int, Query(ge=0, le=MAX_POSITION)] = 0,
        limit: Annotated[int, Query(ge=1, le=10_000)] = 1000,
    ):
        """Missions the log holds, by id, with their state (from the daemon's read model)."""
        return board.listing(state)[offset : offset + limit]

    @app.get("/missions/{mission_id}", response_model=MissionOut, responses=errors(*guarded, 404, 422))
    def get_mission(mission_id: Annotated[str, Path(min_length=1, max_length=MISSION_ID_LENGTH)]):
        """The mission's state folded from its stream now."""
        records = store.read_stream(f"mission-{mission_id}", decode=False)
        if not records:
            return _error(404, f"no mission {_quoted(mission_id)}")
        view = fold_mission(mission_id, records)
        for request in view.help_requests:
            request["answered"] = request["request_id"] in board.answered
        return view.as_json()

    @app.get("/missions/{mission_id}/events", response_model=list[RecordOut], responses=errors(*guarded, 404, 422))
    def mission_events(
        mission_id: Annotated[str, Path(min_length=1, max_length=MISSION_ID_LENGTH)],
        from_version: Annotated[int, Query(ge=1, le=MAX_POSITION)] = 1,
        limit: Annotated[int | None, Query(ge=1, le=MAX_POSITION)] = None,
    ):
        """The mission stream's events from `from_version`, at most `limit`."""
        if not store.stream_version(f"mission-{mission_id}"):
            return _error(404, f"no mission {_quoted(mission_id)}")
        records = store.read_stream(f"mission-{mission_id}", from_version, decode=False)
        return [record_json(r) for r in records[:limit]]

    @app.get(
        "/events/stream",
        response_class=EventStreamResponse,
        responses={
            200: {
                "description": "Server-Sent Events, one per log event (`id` its position, `event` its type, "
                "`data` the event as JSON), live until the client or the daemon goes",
                "content": {"text/event-stream": {"schema": {"type": "string"}}},
            },
            **errors(*guarded, 404, 422),
        },
    )
    async def event_stream(
        start: Annotated[int, Query(alias="from", ge=1, le=MAX_POSITION)] = 1,
        mission: Annotated[str | None, Query(min_length=1, max_length=MISSION_ID_LENGTH)] = None,
        last_event_id: Annotated[str | None, Header(max_length=20)] = None,
    ):
        """Server-Sent Events of the log from position `from` (or after `Last-Event-ID`), live; with `mission`,
        that mission's events only (404 for a mission the log does not hold)."""
        if mission is not None and not await run_in_threadpool(store.stream_version, f"mission-{mission}"):
            return _error(404, f"no mission {_quoted(mission)}")
        if last_event_id is not None:
            text = last_event_id.strip()
            if not (text.isascii() and text.isdigit()) or int(text) >= MAX_POSITION:
                return _problems(
                    [
                        FieldProblem(
                            ("header", "last-event-id"),
                            f"Last-Event-ID must be an event position below {MAX_POSITION}",
                            last_event_id,
                        )
                    ]
                )
            start = int(text) + 1
        closed = threading.Event()
        items = live_frames(store, start, _EitherSet(closed, service.stop), service.fleet if mission is None else None)
        stream = None if mission is None else f"mission-{mission}"

        async def frames():
            try:
                yield ": amrorch event stream\n\n"
                async for r in iterate_in_threadpool(items):
                    if isinstance(r, dict):  # live poses: no id, so Last-Event-ID resumes the log only
                        yield f"event: poses\ndata: {json.dumps(r)}\n\n"
                        continue
                    if stream is not None and r.stream_id != stream and r.correlation_id != mission:
                        continue
                    yield f"id: {r.position}\nevent: {r.event_type}\ndata: {json.dumps(record_json(r))}\n\n"
            finally:
                closed.set()

        return EventStreamResponse(frames(), headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"})

    @app.get(
        "/operator/requests",
        response_model=list[FleetRequestOut],
        responses=errors(*guarded, 422),
    )
    def list_requests(state: RequestState = "pending") -> list[dict[str, Any]]:
        """Help requests across the fleet, newest first (`pending`: not answered, mission still open), each
        with what the robot needs (Fig. 14: component, code, location, shelf, parts per box, quantity)."""
        catalog = service.catalog
        return [request_card(r, catalog.facts, catalog.destinations) for r in board.help_requests(state)]

    @app.post(
        "/operator/requests/{request_id}",
        response_model=AnswerOut,
        responses=errors(*guarded, 404, 409, 413, 422),
    )
    def post_answer(
        request_id: Annotated[str, Path(min_length=1, max_length=REQUEST_ID_LENGTH)],
        answer: AnswerIn,
        idempotency_key: Annotated[
            str | None, Header(min_length=1, max_length=IDEMPOTENCY_KEY_LENGTH, pattern=IDEMPOTENCY_KEY)
        ] = None,
    ):
        """Answer a robot's help request (Fig. 14): exactly one answer is taken; 409 once it is answered,
        timed out, or its mission has ended. A repeat with the same Idempotency-Key returns the first answer."""
        found = _find_request(store, board, request_id)
        if found is None:
            return _error(404, f"no help request {_quoted(request_id)}")
        mission_id, options = found
        if options == [REBOOT]:
            robot = board.robot_of(mission_id) or "its robot"
            return _error(
                409,
                f"help request {_quoted(request_id)} is answered by returning {robot} to service "
                f"(POST /robots/{robot}/service with in_service true)",
            )
        problems = service.catalog.answer_problems(answer, options)
        if problems:
            closed = request_state(store.read_stream(f"mission-{mission_id}", decode=False), request_id, mission_id)
            if closed is not None and (closed.answered or closed.mission_ended):
                why = "is answered already" if closed.answered else "belongs to a mission that has ended"
                return _error(409, f"help request {_quoted(request_id)} {why}")
            return _problems(problems)
        event = OperatorResponded(
            request_id, answer.action, answer.operator, answer.quantity, answer.destination, answer.note
        )
        try:
            position = answer_request(store, mission_id, event, idempotency_key=idempotency_key)
        except RequestNotFound:
            return _error(404, f"no help request {_quoted(request_id)}")
        except RequestClosed as exc:
            return _error(409, str(exc))
        board.note_answered(request_id)
        return {"request_id": request_id, "action": answer.action, "position": position}

    @app.get("/world", response_model=WorldOut, responses=errors(*guarded))
    def get_world() -> dict[str, Any]:
        """The fleet's world: its sim time, pace, and which worker owns it."""
        if service.fleet is None:
            return {"scenario": None, "sim_time": None, "pace": None, "owner": None, "robots": 0}
        return service.fleet.world()

    @app.get("/robots", response_model=list[RobotOut], responses=errors(*guarded))
    def get_robots() -> list[dict[str, Any]]:
        """Every robot: pose, battery, state, current mission, in service or not."""
        return [] if service.fleet is None else service.fleet.robots()

    @app.get("/robots/{robot}", response_model=RobotOut, responses=errors(*guarded, 404, 422))
    def get_robot(robot: Annotated[str, Path(min_length=1, max_length=ROBOT_NAME_LENGTH)]):
        """One robot (see /robots); 404 for a robot the fleet does not know."""
        found = None if service.fleet is None else service.fleet.robot(robot)
        if found is None:
            return _error(404, f"no robot {_quoted(robot)}")
        return found

    @app.post(
        "/robots/{robot}/service",
        response_model=ServiceOut,
        responses={
            201: {"model": ServiceOut, "description": "The service change was recorded"},
            **errors(*guarded, 404, 409, 413, 422),
        },
        status_code=200,
    )
    def post_service(
        robot: Annotated[str, Path(min_length=1, max_length=ROBOT_NAME_LENGTH)],
        change: ServiceIn,
        idempotency_key: Annotated[
            str | None, Header(min_length=1, max_length=IDEMPOTENCY_KEY_LENGTH, pattern=IDEMPOTENCY_KEY)
        ] = None,
    ):
        """Take a robot out of service (its queued work is re-assigned; it gets none) or return it (201); a
        return answers its `reboot` help requests. 409 when it is in that state already; a repeat with the
        same Idempotency-Key returns the first (200)."""
        service.catalog.refresh()
        if robot not in service.catalog.robots:
            return _error(404, f"no robot {_quoted(robot)}")
        dispatcher.catch_up()
        if idempotency_key is None and dispatcher.book.robot_in_service(robot) == change.in_service:
            state = "in service" if change.in_service else "out of service"
            return _error(409, f"robot {_quoted(robot)} is {state} already")
        answers = ()
        if change.in_service:
            answers = open_reboot_requests(store.read_all(decode=False), robot, board.answered)
        event = RobotServiceChanged(robot, change.in_service, change.operator, change.reason, answers)
        recorded = change_service(store, event, idempotency_key)
        if recorded.created:
            for request_id in answers:
                board.note_answered(request_id)
        elif dispatcher.book.robot_in_service(robot) != change.in_service:
            return _error(409, "this Idempotency-Key was used for a different service change")
        body = {"robot": robot, "in_service": change.in_service, "position": recorded.position,
                "created": recorded.created}  # fmt: skip
        return JSONResponse(body, status_code=201 if recorded.created else 200)

    @app.post(
        "/missions/{mission_id}/orders",
        status_code=201,
        response_model=CommandOut,
        responses={
            200: {"model": CommandOut, "description": "A repeated Idempotency-Key: nothing was written"},
            **errors(*guarded, 404, 409, 413, 422),
        },
    )
    def post_order(
        mission_id: Annotated[str, Path(min_length=1, max_length=MISSION_ID_LENGTH)],
        order: OrderIn,
        idempotency_key: Annotated[
            str | None, Header(min_length=1, max_length=IDEMPOTENCY_KEY_LENGTH, pattern=IDEMPOTENCY_KEY)
        ] = None,
    ):
        """Add an order to a running mission (OrderAdded; the planner merges it into the current plan).
        409 once the mission has ended or when it has an order of that id already."""
        service.catalog.refresh()
        problems = service.catalog.order_problems(order)
        if problems:
            return _problems(problems)
        records = store.read_stream(f"mission-{mission_id}", decode=False)
        if not records:
            return _error(404, f"no mission {_quoted(mission_id)}")
        mine = None if idempotency_key is None else f"order:{mission_id}:{idempotency_key}"
        view = fold_mission(mission_id, records)
        retry = mine is not None and any(r.command_id == mine for r in records)
        if any(o.get("order_id") == order.order_id for o in view.orders) and not retry:
            return _error(409, f"mission {_quoted(mission_id)} has an order {_quoted(order.order_id)} already")
        same = next((o for o in view.orders if order.component and o.get("component") == order.component), None)
        if same is not None and not retry:
            return _error(
                409,
                f"mission {_quoted(mission_id)} orders {_quoted(order.component)} already (order {same['order_id']!r})",
            )
        payload = MissionOrder.from_payload(order.model_dump()).payload()
        try:
            recorded = mission_command(store, mission_id, OrderAdded(mission_id, payload), "order", idempotency_key)
        except MissionNotFound:
            return _error(404, f"no mission {_quoted(mission_id)}")
        except MissionStateConflict as exc:
            return _error(409, str(exc))
        except CommandReused:
            return _error(409, "this Idempotency-Key was used for a different command")
        body = {"mission_id": mission_id, "event_type": "OrderAdded", "position": recorded.position,
                "created": recorded.created}  # fmt: skip
        return JSONResponse(body, status_code=201 if recorded.created else 200)

    def _command(mission_id: str, event, kind: str, idempotency_key: str | None, check=None):
        """Record a mission command (see `mission_commands`); `check(view)` names a state that forbids it."""
        records = store.read_stream(f"mission-{mission_id}", decode=False)
        if not records:
            return _error(404, f"no mission {_quoted(mission_id)}")
        mine = None if idempotency_key is None else f"{kind}:{mission_id}:{idempotency_key}"
        if check is not None and (mine is None or not any(r.command_id == mine for r in records)):
            view = fold_mission(mission_id, records)
            why = f"has ended ({view.state})" if view.state in ENDED else check(view)
            if why:
                return _error(409, f"mission {_quoted(mission_id)} {why}")
        try:
            recorded = mission_command(store, mission_id, event, kind, idempotency_key)
        except MissionNotFound:
            return _error(404, f"no mission {_quoted(mission_id)}")
        except MissionStateConflict as exc:
            return _error(409, str(exc))
        except CommandReused:
            return _error(409, "this Idempotency-Key was used for a different command")
        body = {"mission_id": mission_id, "event_type": type(event).event_type, "position": recorded.position,
                "created": recorded.created}  # fmt: skip
        return JSONResponse(body, status_code=201 if recorded.created else 200)

    @app.post(
        "/missions/{mission_id}/cancel",
        status_code=201,
        response_model=CommandOut,
        responses={
            200: {"model": CommandOut, "description": "A repeated Idempotency-Key: nothing was written"},
            **errors(*guarded, 404, 409, 413, 422),
        },
    )
    def post_cancel(
        mission_id: Annotated[str, Path(min_length=1, max_length=MISSION_ID_LENGTH)],
        cancel: CancelIn,
        idempotency_key: Annotated[
            str | None, Header(min_length=1, max_length=IDEMPOTENCY_KEY_LENGTH, pattern=IDEMPOTENCY_KEY)
        ] = None,
    ):
        """Cancel a mission (CancellationRequested): its open orders are dropped, what runs is halted, the robot
        goes back to its dock, and it ends with MissionCancelled. 409 once it has ended or was cancelled."""
        event = CancellationRequested(mission_id, cancel.operator, cancel.reason)
        return _command(
            mission_id, event, "cancel", idempotency_key, lambda v: "is cancelled already" if v.cancel_requested else ""
        )

    @app.patch(
        "/missions/{mission_id}",
        status_code=201,
        response_model=CommandOut,
        responses={
            200: {"model": CommandOut, "description": "A repeated Idempotency-Key: nothing was written"},
            **errors(*guarded, 404, 409, 413, 422),
        },
    )
    def patch_mission(
        mission_id: Annotated[str, Path(min_length=1, max_length=MISSION_ID_LENGTH)],
        patch: MissionPatchIn,
        idempotency_key: Annotated[
            str | None, Header(min_length=1, max_length=IDEMPOTENCY_KEY_LENGTH, pattern=IDEMPOTENCY_KEY)
        ] = None,
    ):
        """Change a mission's priority (for its open orders) or deadline (MissionUpdated). 422 when it changes
        nothing; 409 once the mission has ended or is cancelled."""
        if patch.priority is None and patch.deadline is None:
            return _problems([FieldProblem(("body",), "give a priority or a deadline to change")])
        event = MissionUpdated(mission_id, patch.priority, patch.deadline, patch.operator)
        return _command(
            mission_id, event, "update", idempotency_key, lambda v: "is cancelled" if v.cancel_requested else ""
        )

    @app.post(
        "/missions/{mission_id}/plan",
        status_code=201,
        response_model=CommandOut,
        responses={
            200: {"model": CommandOut, "description": "A repeated Idempotency-Key: nothing was written"},
            **errors(*guarded, 404, 409, 413, 422),
        },
    )
    def post_plan(
        mission_id: Annotated[str, Path(min_length=1, max_length=MISSION_ID_LENGTH)],
        written: PlanIn,
        idempotency_key: Annotated[
            str | None, Header(min_length=1, max_length=IDEMPOTENCY_KEY_LENGTH, pattern=IDEMPOTENCY_KEY)
        ] = None,
    ):
        """Give a mission a plan written by a person (PDDL plan text, Fig. 3): checked against the world and
        the mission's open orders as the log has them now, then dispatched (PlanSubmitted) or refused with the
        failing step (422). 409 once the mission has ended or is cancelled."""
        records = store.read_stream(f"mission-{mission_id}", decode=False)
        if not records:
            return _error(404, f"no mission {_quoted(mission_id)}")
        view = fold_mission(mission_id, records)
        if view.state in ENDED or view.cancel_requested or not view.robot:
            why = "has no robot yet" if not view.robot else "has ended or is cancelled"
            return _error(409, f"mission {_quoted(mission_id)} {why}")
        try:
            world = written_plan_world(store, view)
        except OrchestratorError as exc:
            return _error(409, f"mission {_quoted(mission_id)}: its world cannot be planned: {exc}")
        check = check_written_plan(written.plan, world, "plan")
        if check.error is not None:
            return _problems([FieldProblem(("body", "plan"), check.error)])
        event = PlanSubmitted(mission_id, check.actions, written.plan, written.author)
        return _command(
            mission_id, event, "plan", idempotency_key, lambda v: "is cancelled" if v.cancel_requested else ""
        )

    @app.get(
        "/healthz",
        response_model=HealthOut,
        responses={503: {"model": HealthOut, "description": "The log is unreachable or the worker failed"}},
    )
    def healthz():
        """Liveness: the log is reachable and the worker (if any) has not failed; 503 otherwise."""
        try:
            position = store.last_position()
        except Exception as exc:
            return JSONResponse({"status": "unavailable", "detail": str(exc), **service.health}, status_code=503)
        failed = service.health.get("worker") == "failed"
        return JSONResponse(
            {"status": "failed" if failed else "ok", "log_position": position, **service.health},
            status_code=503 if failed else 200,
        )

    @app.get(
        "/metrics",
        response_class=PlainTextResponse,
        responses={
            200: {
                "description": "Prometheus text exposition",
                "content": {"text/plain": {"schema": {"type": "string"}}},
            },
            **errors(*guarded),
        },
    )
    def metrics():
        """Prometheus text exposition."""
        return PlainTextResponse(generate_latest(service.registry), media_type=CONTENT_TYPE_LATEST)

    if service.sparql is not None:
        runner = service.sparql

        # One route for both methods, so a 405 lists both in Allow; openapi.py documents each.
        @app.api_route("/sparql", methods=["GET", "POST"], responses=errors(*guarded, 413))
        async def sparql(request: Request) -> Response:
            """SPARQL 1.1 Protocol query (read-only): GET with `query=`, POST as a form or `application/sparql-query`."""
            return await answer_sparql(request, runner, service.stop)

    install_console(app, service, mission_id_length=MISSION_ID_LENGTH, guarded=guarded)
    install_openapi(app, service.catalog)
    return app


def _find_request(store: EventStore, board: MissionBoard, request_id: str) -> tuple[str, list[str]] | None:
    """(mission id, options) of help request `request_id`, or None if the log has no such request."""
    mission_id = board.requests.get(request_id)
    streams = [f"mission-{mission_id}"] if mission_id else store.stream_ids("mission-")
    for stream in streams:
        for r in store.read_stream(stream, decode=False):
            if r.event_type == "HelpRequested" and r.payload.get("request_id") == request_id:
                return stream.removeprefix("mission-"), list(r.payload.get("options", ()))
    return None
