"""Queries with a time limit: a child process owns the projection and answers over a pipe.

pyoxigraph cannot interrupt a running query from Python, so a query past its
limit is cancelled by killing the child; a fresh one starts for the next query.
That is safe because the projection commits each batch with its checkpoint
(`projection.py`). The child follows the log while idle and catches up before
every query. It is not an HTTP layer (that is `endpoint.py`).
"""

from __future__ import annotations

import multiprocessing
import threading
from multiprocessing.connection import Connection
from pathlib import Path

from orchestrator.errors import OrchestratorError, StoreError
from orchestrator.knowledge.sparql import (
    QueryOutput,
    QuerySyntaxError,
    QueryTimedOut,
    UpdateNotAllowed,
    is_update,
)

_ERRORS: dict[str, type[OrchestratorError]] = {
    "syntax": QuerySyntaxError,
    "update": UpdateNotAllowed,
    "error": StoreError,
}


def _serve(conn: Connection, database_url: str, projection_path: str) -> None:
    """The child: fold the log, then answer (query, format) requests until the pipe closes."""
    from orchestrator.knowledge.projection import Projection
    from orchestrator.knowledge.sparql import run_query
    from orchestrator.store import open_store

    try:
        event_store = open_store(database_url)
        projection = Projection(projection_path)
        projection.catch_up(event_store)
    except OrchestratorError as exc:
        conn.send(("error", str(exc)))
        return
    # Keep folding new events while idle, so a query rarely waits for a catch-up.
    stop = threading.Event()
    follower = threading.Thread(target=_follow, args=(projection, event_store, stop), daemon=True)
    follower.start()
    conn.send(("ready", b"", ""))
    while True:
        try:
            query, fmt = conn.recv()
        except EOFError:
            stop.set()
            return
        try:
            projection.catch_up(event_store)
            out = run_query(projection.store, query, fmt)
            conn.send(("ok", out.body, out.media_type))
        except QuerySyntaxError as exc:
            conn.send(("syntax", str(exc)))
        except UpdateNotAllowed as exc:
            conn.send(("update", str(exc)))
        except OrchestratorError as exc:
            conn.send(("error", str(exc)))


def _follow(projection, event_store, stop: threading.Event) -> None:
    try:
        projection.follow(event_store, stop)
    except OrchestratorError:
        pass  # the next query's own catch-up reports the problem to the caller


class QueryWorker:
    """Runs read-only queries on the projection of `database_url`, each within `timeout` seconds.

    Calls are serialised (the child owns the projection's lock). Thread-safe.
    """

    def __init__(
        self, database_url: str, projection_path: str | Path, *, timeout: float = 10.0, start_timeout: float = 120.0
    ) -> None:
        self.database_url = database_url
        self.projection_path = str(projection_path)
        self.timeout = timeout
        self.start_timeout = start_timeout
        self._lock = threading.Lock()
        self._process: multiprocessing.process.BaseProcess | None = None
        self._conn: Connection | None = None
        self.restarts = 0

    def _start(self) -> Connection:
        context = multiprocessing.get_context("spawn")
        parent, child = context.Pipe()
        process = context.Process(target=_serve, args=(child, self.database_url, self.projection_path), daemon=True)
        process.start()
        child.close()
        if not parent.poll(self.start_timeout):
            process.kill()
            raise StoreError(f"SPARQL query worker did not start within {self.start_timeout}s")
        try:
            kind, *rest = parent.recv()
        except EOFError:
            raise StoreError("SPARQL query worker exited while starting") from None
        if kind != "ready":
            process.join(5)
            raise StoreError(f"SPARQL query worker could not start: {rest[0]}")
        self._process, self._conn = process, parent
        return parent

    def start(self) -> None:
        """Start the child now (it folds the log first), so a problem shows before serving."""
        with self._lock:
            if self._conn is None:
                self._start()

    def _stop(self) -> None:
        if self._process is not None:
            self._process.kill()
            self._process.join(10)
        if self._conn is not None:
            self._conn.close()
        self._process, self._conn = None, None

    def run(self, query: str, fmt: str = "json") -> QueryOutput:
        """The serialised answer; raises UpdateNotAllowed, QuerySyntaxError, QueryTimedOut, StoreError."""
        if is_update(query):
            raise UpdateNotAllowed("SPARQL UPDATE is not allowed: this endpoint is read-only")
        with self._lock:
            conn = self._conn or self._start()
            try:
                conn.send((query, fmt))
                ready = conn.poll(self.timeout) if self.timeout > 0 else True
            except (OSError, EOFError):
                ready = False
            if not ready:
                self._stop()
                self.restarts += 1
                raise QueryTimedOut(f"query cancelled: it ran longer than {self.timeout:g}s")
            try:
                kind, *rest = conn.recv()
            except EOFError:
                self._stop()
                raise StoreError("SPARQL query worker died while answering") from None
        if kind == "ok":
            return QueryOutput(rest[0], rest[1])
        raise _ERRORS[kind](rest[0])

    def close(self) -> None:
        with self._lock:
            self._stop()
