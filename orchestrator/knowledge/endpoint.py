"""The read-only SPARQL 1.1 Protocol endpoint as an ASGI app (`create_sparql_app`).

GET with `query=`, POST as a form or as `application/sparql-query`; answers in
SPARQL JSON, XML, CSV or TSV by the `format` parameter or the Accept header.
Malformed query -> 400 (parser message and position), update -> 403, past the
time limit -> 503. It serves no UPDATE operation and holds no store itself:
the daemon or `amrorch sparql serve` passes a runner (`QueryWorker`).
"""

from __future__ import annotations

from typing import Protocol
from urllib.parse import parse_qs

from starlette.applications import Starlette
from starlette.concurrency import run_in_threadpool
from starlette.requests import Request
from starlette.responses import PlainTextResponse, Response
from starlette.routing import Route

from orchestrator.errors import OrchestratorError
from orchestrator.knowledge.sparql import (
    FORMATS,
    QueryOutput,
    QuerySyntaxError,
    QueryTimedOut,
    UpdateNotAllowed,
)

_BY_MEDIA = {media: name for name, (media, results, _) in FORMATS.items() if results is not None}
_BY_MEDIA.update({"application/json": "json", "text/xml": "xml", "application/xml": "xml"})
_ALIASES = {name: name for name in _BY_MEDIA.values()} | _BY_MEDIA


class QueryRunner(Protocol):
    def run(self, query: str, fmt: str = "json") -> QueryOutput: ...


def negotiate(format_param: str | None, accept: str | None) -> str | None:
    """The result format for a request: `format` wins, then the best Accept entry; None if unacceptable."""
    if format_param:
        return _ALIASES.get(format_param.strip().lower())
    if not accept:
        return "json"
    choices = []
    for index, part in enumerate(accept.split(",")):
        media, *params = [p.strip() for p in part.split(";")]
        quality = 1.0
        for param in params:
            if param.startswith("q="):
                try:
                    quality = float(param[2:])
                except ValueError:
                    quality = 0.0
        choices.append((-quality, index, media.lower()))
    for negative_quality, _, media in sorted(choices):
        if negative_quality >= 0:
            continue
        if media in _BY_MEDIA:
            return _BY_MEDIA[media]
        if media in ("*/*", "application/*", "text/*"):
            return "json" if media != "text/*" else "csv"
    return None


def create_sparql_app(runner: QueryRunner, *, path: str = "/sparql") -> Starlette:
    """An ASGI app serving the SPARQL 1.1 Protocol query operation at `path`."""
    return Starlette(routes=[sparql_route(runner, path)])


def sparql_route(runner: QueryRunner, path: str = "/sparql") -> Route:
    """The endpoint as one route, for a host app: `fastapi_app.router.routes.append(sparql_route(w))`."""

    async def sparql(request: Request) -> Response:
        params = {k: v[-1] for k, v in parse_qs(request.url.query, keep_blank_values=True).items()}
        query = params.get("query")
        if request.method == "POST":
            content_type = request.headers.get("content-type", "").split(";")[0].strip().lower()
            body = (await request.body()).decode("utf-8", errors="replace")
            if content_type == "application/sparql-update":
                return _error(403, "SPARQL UPDATE is not allowed: this endpoint is read-only")
            if content_type == "application/sparql-query":
                query = body
            elif content_type in ("application/x-www-form-urlencoded", ""):
                form = {k: v[-1] for k, v in parse_qs(body, keep_blank_values=True).items()}
                if "update" in form:
                    return _error(403, "SPARQL UPDATE is not allowed: this endpoint is read-only")
                params.update(form)
                query = form.get("query", query)
            else:
                return _error(415, f"unsupported content type {content_type!r}")
        if "update" in params:
            return _error(403, "SPARQL UPDATE is not allowed: this endpoint is read-only")
        if not query:
            return _error(400, "missing `query` parameter")
        fmt = negotiate(params.get("format") or params.get("output"), request.headers.get("accept"))
        if fmt is None:
            return _error(406, "no acceptable result format: use JSON, XML, CSV or TSV")
        try:
            out = await run_in_threadpool(runner.run, query, fmt)
        except UpdateNotAllowed as exc:
            return _error(403, str(exc))
        except QuerySyntaxError as exc:
            return _error(400, str(exc))
        except QueryTimedOut as exc:
            return _error(503, str(exc))
        except OrchestratorError as exc:
            return _error(500, str(exc))
        return Response(out.body, media_type=out.media_type)

    return Route(path, sparql, methods=["GET", "POST"])


def _error(status: int, message: str) -> PlainTextResponse:
    return PlainTextResponse(message + "\n", status_code=status)
