"""The HTTP API of the daemon (FastAPI): goals, missions, the live event stream, operator answers, SPARQL.

`create_app(service)` builds the app over a `ServiceState` (store, board, world
catalogue, policy, metrics); it starts no threads and opens nothing. Errors map
to statuses here: unknown names 422 (naming the field), unknown mission or
request 404, a second answer or a taken mission id 409, a missing token 401.
"""

from __future__ import annotations

import hmac
import json
import threading
from dataclasses import dataclass, field
from typing import Annotated, Any, Literal

from fastapi import FastAPI, Header, Query
from fastapi.responses import JSONResponse, PlainTextResponse, StreamingResponse
from prometheus_client import CONTENT_TYPE_LATEST, CollectorRegistry, generate_latest
from starlette.concurrency import iterate_in_threadpool

from orchestrator.events import OperatorResponded, PolicyConfigured
from orchestrator.knowledge.endpoint import QueryRunner, sparql_route
from orchestrator.service.answers import RequestClosed, RequestNotFound, answer_request
from orchestrator.service.fleet_views import FleetViews, live_frames
from orchestrator.service.goals import (
    AnswerIn,
    FieldProblem,
    GoalIn,
    IdempotencyConflict,
    MissionExists,
    WorldCatalog,
    accept_goal,
)
from orchestrator.service.views import MissionBoard, fold_mission
from orchestrator.store import EventStore, RecordedEvent

OPEN_PATHS = frozenset({"/healthz"})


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
    fleet: FleetViews | None = None


class _EitherSet:
    """Set when either event is: a stream ends on client disconnect or daemon shutdown."""

    def __init__(self, a: threading.Event, b: threading.Event) -> None:
        self.a, self.b = a, b

    def is_set(self) -> bool:
        return self.a.is_set() or self.b.is_set()


class BearerToken:
    """ASGI middleware: every HTTP request but OPEN_PATHS needs `Authorization: Bearer <token>`.

    Plain ASGI rather than Starlette's BaseHTTPMiddleware, which costs a task per request
    and would not pass a streaming response through untouched.
    """

    def __init__(self, app, token: str) -> None:
        self.app = app
        self.token = token.encode()

    async def __call__(self, scope, receive, send) -> None:
        if scope["type"] == "http" and scope["path"] not in OPEN_PATHS:
            given = dict(scope["headers"]).get(b"authorization", b"")
            scheme, _, token = given.partition(b" ")
            if scheme.lower() != b"bearer" or not hmac.compare_digest(token.strip(), self.token):
                response = JSONResponse(
                    {"detail": "missing or wrong bearer token"}, status_code=401, headers={"WWW-Authenticate": "Bearer"}
                )
                await response(scope, receive, send)
                return
        await self.app(scope, receive, send)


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


def create_app(service: ServiceState) -> FastAPI:
    """The API over `service` (see module docstring); OpenAPI at /openapi.json, docs at /docs."""
    app = FastAPI(title="amrorch", version="1", summary="Orchestrate AMR missions over an event log.")
    store, board = service.store, service.board

    if service.token:
        app.add_middleware(BearerToken, token=service.token)

    @app.post("/goals", status_code=201)
    def post_goal(goal: GoalIn, idempotency_key: Annotated[str | None, Header(max_length=200)] = None):
        """Accept a goal as a new mission; a repeated Idempotency-Key returns the first (200)."""
        problems = service.catalog.goal_problems(goal)
        if problems:
            return _problems(problems)
        try:
            accepted = accept_goal(store, goal, service.policy, idempotency_key)
        except MissionExists as exc:
            return _error(409, f"mission {exc.args[0]!r} exists already")
        except IdempotencyConflict:
            return _error(409, "this Idempotency-Key was used for a different goal")
        body = {
            "mission_id": accepted.mission_id,
            "position": accepted.position,
            "created": accepted.created,
            "url": f"/missions/{accepted.mission_id}",
        }
        return JSONResponse(body, status_code=201 if accepted.created else 200, headers={"Location": body["url"]})

    @app.get("/missions")
    def list_missions(
        state: Literal["accepted", "running", "halted", "completed", "aborted"] | None = None,
        offset: Annotated[int, Query(ge=0)] = 0,
        limit: Annotated[int, Query(ge=1, le=10_000)] = 1000,
    ) -> list[dict[str, Any]]:
        """Missions the log holds, by id, with their state (from the daemon's read model)."""
        return board.listing(state)[offset : offset + limit]

    @app.get("/missions/{mission_id}")
    def get_mission(mission_id: str):
        """The mission's state folded from its stream now."""
        records = store.read_stream(f"mission-{mission_id}", decode=False)
        if not records:
            return _error(404, f"no mission {mission_id!r}")
        view = fold_mission(mission_id, records)
        for request in view.help_requests:
            request["answered"] = request["request_id"] in board.answered
        return view.as_json()

    @app.get("/missions/{mission_id}/events")
    def mission_events(
        mission_id: str, from_version: Annotated[int, Query(ge=1)] = 1, limit: Annotated[int | None, Query(ge=1)] = None
    ):
        """The mission stream's events from `from_version`, at most `limit`."""
        if not store.stream_version(f"mission-{mission_id}"):
            return _error(404, f"no mission {mission_id!r}")
        records = store.read_stream(f"mission-{mission_id}", from_version, decode=False)
        return [record_json(r) for r in records[:limit]]

    @app.get("/events/stream", response_class=StreamingResponse)
    async def event_stream(
        start: Annotated[int, Query(alias="from", ge=1)] = 1,
        mission: str | None = None,
        last_event_id: Annotated[str | None, Header()] = None,
    ):
        """Server-Sent Events of the log from position `from` (or after `Last-Event-ID`), live."""
        if last_event_id is not None:
            if not last_event_id.strip().isdigit():
                return _problems(
                    [
                        FieldProblem(
                            ("header", "last-event-id"), "Last-Event-ID must be an event position", last_event_id
                        )
                    ]
                )
            start = int(last_event_id) + 1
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

        return StreamingResponse(
            frames(), media_type="text/event-stream", headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"}
        )

    @app.get("/operator/requests")
    def list_requests(state: Literal["pending", "answered", "all"] = "pending") -> list[dict[str, Any]]:
        """Help requests across the fleet, newest first (`pending`: not answered, mission still open)."""
        return board.help_requests(state)

    @app.post("/operator/requests/{request_id}")
    def post_answer(
        request_id: str, answer: AnswerIn, idempotency_key: Annotated[str | None, Header(max_length=200)] = None
    ):
        """Answer a robot's help request (Fig. 14): exactly one answer is taken; 409 once it is answered,
        timed out, or its mission has ended."""
        found = _find_request(store, board, request_id)
        if found is None:
            return _error(404, f"no help request {request_id!r}")
        mission_id, options = found
        problems = service.catalog.answer_problems(answer, options)
        if problems:
            return _problems(problems)
        event = OperatorResponded(
            request_id, answer.action, answer.operator, answer.quantity, answer.destination, answer.note
        )
        try:
            position = answer_request(store, mission_id, event, idempotency_key=idempotency_key)
        except RequestNotFound as exc:
            return _error(404, str(exc))
        except RequestClosed as exc:
            return _error(409, str(exc))
        board.note_answered(request_id)
        return {"request_id": request_id, "action": answer.action, "position": position}

    @app.get("/world")
    def get_world() -> dict[str, Any]:
        """The fleet's world: its sim time, pace, and which worker owns it."""
        if service.fleet is None:
            return {"scenario": None, "sim_time": None, "pace": None, "owner": None, "robots": 0}
        return service.fleet.world()

    @app.get("/robots")
    def get_robots() -> list[dict[str, Any]]:
        """Every robot: pose, battery, state, current mission, in service or not."""
        return [] if service.fleet is None else service.fleet.robots()

    @app.get("/robots/{robot}")
    def get_robot(robot: str):
        """One robot (see /robots); 404 for a robot the fleet does not know."""
        found = None if service.fleet is None else service.fleet.robot(robot)
        if found is None:
            return _error(404, f"no robot {robot!r}")
        return found

    @app.get("/healthz")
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

    @app.get("/metrics", response_class=PlainTextResponse)
    def metrics():
        """Prometheus text exposition."""
        return PlainTextResponse(generate_latest(service.registry), media_type=CONTENT_TYPE_LATEST)

    if service.sparql is not None:
        app.router.routes.append(sparql_route(service.sparql, "/sparql"))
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
