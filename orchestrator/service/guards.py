"""What stands before every HTTP route: CORS, the bearer token and the request-size limit.

`add_guards(app, ...)` guards the daemon's API and `amrorch sparql serve` alike. Order, outside
in: CORS (answers a browser's preflight, which carries no token, and labels every answer for
allowed origins), the token (401 before a byte of the body is read), then Starlette's
request-body limit (413 by Content-Length before reading, else once the body read passes
it). It decides nothing about routes.
"""

from __future__ import annotations

import hmac
from collections.abc import Sequence

from starlette.applications import Starlette
from starlette.middleware.body_limit import RequestBodyLimitMiddleware
from starlette.middleware.cors import CORSMiddleware
from starlette.responses import JSONResponse

#: Paths open without a token (liveness probes; `/` leads to the console).
OPEN_PATHS = frozenset({"/healthz", "/", "/console"})
#: Path prefixes open without a token: the console's static pages, which hold no data (their calls need it).
OPEN_PREFIXES = ("/console/",)
#: Default request-body limit: a goal of 100 orders is a few kB, a long SPARQL query tens of kB.
MAX_BODY_BYTES = 1 << 20


class BearerToken:
    """Every HTTP request but OPEN_PATHS and OPEN_PREFIXES needs `Authorization: Bearer <token>`, else 401.

    Plain ASGI rather than Starlette's BaseHTTPMiddleware, which costs a task per request
    and would not pass a streaming response through untouched.
    """

    def __init__(self, app, token: str) -> None:
        self.app = app
        self.token = token.encode()

    async def __call__(self, scope, receive, send) -> None:
        path = scope["path"]
        if scope["type"] == "http" and path not in OPEN_PATHS and not path.startswith(OPEN_PREFIXES):
            given = dict(scope["headers"]).get(b"authorization", b"")
            scheme, _, token = given.partition(b" ")
            if scheme.lower() != b"bearer" or not hmac.compare_digest(token.strip(), self.token):
                response = JSONResponse(
                    {"detail": "missing or wrong bearer token"}, status_code=401, headers={"WWW-Authenticate": "Bearer"}
                )
                await response(scope, receive, send)
                return
        await self.app(scope, receive, send)


def add_guards(
    app: Starlette, *, token: str = "", cors_origins: Sequence[str] = (), max_body_bytes: int | None = MAX_BODY_BYTES
) -> None:
    """Put the size limit, the bearer token (when set) and CORS for `cors_origins` (when any) before `app`.

    `max_body_bytes=None` leaves the limit to the app (FastAPI's own `max_body_size`, whose 413 is JSON).
    """
    # Starlette runs the middleware added last first.
    if max_body_bytes is not None:
        app.add_middleware(RequestBodyLimitMiddleware, max_body_size=max_body_bytes)
    if token:
        app.add_middleware(BearerToken, token=token)
    if cors_origins:
        app.add_middleware(
            CORSMiddleware,
            allow_origins=list(cors_origins),
            allow_methods=["GET", "POST", "OPTIONS"],
            allow_headers=["Authorization", "Content-Type", "Accept", "Idempotency-Key", "Last-Event-ID"],
            expose_headers=["Location", "Retry-After"],
            max_age=600,
        )


__all__ = ["MAX_BODY_BYTES", "OPEN_PATHS", "OPEN_PREFIXES", "BearerToken", "add_guards"]
