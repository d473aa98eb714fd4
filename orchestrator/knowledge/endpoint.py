"""The read-only SPARQL 1.1 Protocol query operation over HTTP (`create_sparql_app`, `answer_sparql`).

GET with `query=`, POST as a form or as `application/sparql-query`; `default-graph-uri` and
`named-graph-uri` (repeatable) name the dataset; the answer's format is the first `format=`
(or `output=`, `results=`) value that fits the answer's kind, else the best Accept entry
(`result_formats.py`). Malformed query, dataset, Accept or text -> 400, update -> 403,
nothing acceptable -> 406, other body types -> 415, the queue full, a query past its time
limit or the endpoint stopping -> 503 (with Retry-After when a retry can help). It holds no
store and runs no query itself: the daemon or `amrorch sparql serve` passes a runner
(`QueryWorker`) whose own threads answer, so the event loop and the host app's threads
never wait for a query. Token, CORS and size limits are the host's (`service/guards.py`).
"""

from __future__ import annotations

import asyncio
import threading
from concurrent.futures import Future
from typing import Protocol
from urllib.parse import parse_qs

from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import PlainTextResponse, Response
from starlette.routing import Route

from orchestrator.errors import OrchestratorError, StoreError
from orchestrator.knowledge.query_worker import QueryCancelled, QueryRequest, QueueFull
from orchestrator.knowledge.result_formats import excerpt
from orchestrator.knowledge.sparql import (
    Dataset,
    DatasetError,
    MalformedAccept,
    NotAcceptable,
    QueryOutput,
    QuerySyntaxError,
    QueryTimedOut,
    ResultPreference,
    UpdateNotAllowed,
)

#: Parameters that choose a result format by name (SPARQLWrapper sends all three).
FORMAT_PARAMETERS = ("format", "output", "results")
#: Seconds a running query may still finish once the endpoint is told to stop.
SHUTDOWN_GRACE = 1.0
_POLL = 0.1


class QueryRunner(Protocol):
    def submit(self, request: QueryRequest) -> Future[QueryOutput]: ...


class ProtocolError(Exception):
    """A request the protocol refuses before any query runs: its status and message."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status = status


def _decode(data: bytes, what: str) -> str:
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ProtocolError(400, f"{what} is not UTF-8 (byte {exc.start})") from None


def _parameters(text: str, what: str) -> dict[str, list[str]]:
    try:
        return parse_qs(text, keep_blank_values=True, errors="strict")
    except UnicodeDecodeError:
        raise ProtocolError(400, f"{what}: a percent-encoded value is not UTF-8") from None


async def read_query_request(request: Request) -> QueryRequest:
    """The query, dataset and format preference of a protocol request; raises ProtocolError."""
    params = _parameters(request.url.query, "query string")
    query_values = params.get("query", [])
    if request.method == "POST":
        content_type = request.headers.get("content-type", "").split(";")[0].strip().lower()
        body = await request.body()
        if content_type == "application/sparql-update":
            raise ProtocolError(403, "SPARQL UPDATE is not allowed: this endpoint is read-only")
        if content_type == "application/sparql-query":
            query_values = [_decode(body, "the query body")]
        elif content_type in ("application/x-www-form-urlencoded", ""):
            form = _parameters(_decode(body, "the form body"), "form body")
            if "update" in form:
                raise ProtocolError(403, "SPARQL UPDATE is not allowed: this endpoint is read-only")
            for key, values in form.items():
                params.setdefault(key, []).extend(values)
            query_values = form.get("query", query_values)
        else:
            raise ProtocolError(
                415,
                f"unsupported content type {excerpt(content_type)!r}: "
                "use application/x-www-form-urlencoded or application/sparql-query",
            )
    if "update" in params:
        raise ProtocolError(403, "SPARQL UPDATE is not allowed: this endpoint is read-only")
    if len(query_values) > 1:
        raise ProtocolError(400, f"{len(query_values)} `query` parameters: send exactly one")
    if not query_values or not query_values[0].strip():
        raise ProtocolError(400, "missing `query` parameter")
    formats = tuple(v for name in FORMAT_PARAMETERS for v in params.get(name, ()) if v.strip())
    dataset = Dataset(tuple(params.get("default-graph-uri", ())), tuple(params.get("named-graph-uri", ())))
    return QueryRequest(query_values[0], ResultPreference(formats, request.headers.get("accept")), dataset)


async def answer_sparql(request: Request, runner: QueryRunner, stop: threading.Event | None = None) -> Response:
    """Answer one protocol request with `runner` (see the module docstring for the statuses)."""
    try:
        query = await read_query_request(request)
    except ProtocolError as exc:
        return _error(exc.status, str(exc))
    try:
        future = runner.submit(query)
    except QueueFull as exc:
        return _error(503, str(exc), retry_after=exc.retry_after)
    except UpdateNotAllowed as exc:
        return _error(403, str(exc))
    except QueryCancelled as exc:
        return _error(503, str(exc), retry_after=1)
    waited = asyncio.wrap_future(future)
    waited.add_done_callback(_consume)
    stopping_since: float | None = None
    loop = asyncio.get_running_loop()
    while not waited.done():
        await asyncio.wait({waited}, timeout=_POLL)
        if waited.done():
            break
        if stop is not None and stop.is_set():
            stopping_since = stopping_since or loop.time()
            if loop.time() - stopping_since >= SHUTDOWN_GRACE:
                future.cancel()
                return _error(503, "the SPARQL endpoint is shutting down", retry_after=1)
        if await request.is_disconnected():
            future.cancel()  # a query still waiting for a thread is dropped; a running one runs out
            return _error(503, "the client went away")
    if future.cancelled():
        return _error(503, "the SPARQL endpoint is shutting down", retry_after=1)
    exc = future.exception()
    if exc is None:
        out = future.result()
        return Response(out.body, media_type=out.media_type, headers={"Vary": "Accept"})
    return _failure(exc)


def _consume(waited: asyncio.Future) -> None:
    # The outcome is read from the concurrent future; mark the asyncio one's as read too.
    if not waited.cancelled():
        waited.exception()


def _failure(exc: BaseException) -> Response:
    if isinstance(exc, (QuerySyntaxError, DatasetError, MalformedAccept)):
        return _error(400, str(exc))
    if isinstance(exc, UpdateNotAllowed):
        return _error(403, str(exc))
    if isinstance(exc, NotAcceptable):
        return _error(406, str(exc))
    if isinstance(exc, QueryTimedOut):
        return _error(503, str(exc))
    if isinstance(exc, QueueFull):
        return _error(503, str(exc), retry_after=exc.retry_after)
    if isinstance(exc, (QueryCancelled, StoreError)):
        return _error(503, str(exc), retry_after=1)
    if isinstance(exc, OrchestratorError):
        return _error(500, str(exc))
    raise exc


def sparql_route(runner: QueryRunner, path: str = "/sparql", stop: threading.Event | None = None) -> Route:
    """The endpoint as one route, for a host app: `app.router.routes.append(sparql_route(worker))`."""

    async def sparql(request: Request) -> Response:
        return await answer_sparql(request, runner, stop)

    return Route(path, sparql, methods=["GET", "POST"])


def create_sparql_app(runner: QueryRunner, *, path: str = "/sparql", stop: threading.Event | None = None) -> Starlette:
    """An ASGI app serving the SPARQL 1.1 Protocol query operation at `path`."""
    return Starlette(routes=[sparql_route(runner, path, stop)])


def _error(status: int, message: str, *, retry_after: int | None = None) -> PlainTextResponse:
    headers = {"Retry-After": str(retry_after)} if retry_after is not None else None
    return PlainTextResponse(message + "\n", status_code=status, headers=headers)


__all__ = ["ProtocolError", "QueryRunner", "answer_sparql", "create_sparql_app", "read_query_request", "sparql_route"]
