"""Queries with a time limit and a bounded queue: a child process owns the projection, threads of our own wait.

pyoxigraph cannot interrupt a running query from Python, so a query past its limit is
cancelled by killing the child; a fresh one starts for the next query. That is safe
because the projection commits each batch with its checkpoint (`projection.py`). The
child answers `concurrency` queries at once (one pipe and one thread each; pyoxigraph
releases the GIL while it evaluates), follows the log while idle and catches up before
every query. A query that was running when another one's time ran out is sent again to
the fresh child (each run has the whole time limit, at most four runs). Callers `submit` and get a Future, resolved on
the worker's own threads, so a web server never lends a thread of its own to a query;
past `concurrency + queue` queries in flight `submit` refuses at once (QueueFull).
It is not an HTTP layer (that is `endpoint.py`).
"""

from __future__ import annotations

import contextlib
import itertools
import math
import multiprocessing
import os
import threading
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor, wait
from dataclasses import dataclass, field
from multiprocessing.connection import Connection
from pathlib import Path

from orchestrator.errors import OrchestratorError, StoreError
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
    is_update,
)
from orchestrator.store.retry import ride_out

_ERRORS: dict[str, type[OrchestratorError]] = {
    "syntax": QuerySyntaxError,
    "update": UpdateNotAllowed,
    "dataset": DatasetError,
    "accept": MalformedAccept,
    "unacceptable": NotAcceptable,
    "error": StoreError,
}
#: Times a query is sent again after the child it ran in was killed for another query.
_RESENDS = 3


class QueueFull(OrchestratorError):
    """Too many queries in flight; `retry_after` is a fair number of seconds to wait (HTTP 503)."""

    def __init__(self, message: str, retry_after: int) -> None:
        super().__init__(message)
        self.retry_after = retry_after


class QueryCancelled(OrchestratorError):
    """The worker is shutting down; the query was dropped or cut short (HTTP 503)."""


@dataclass(frozen=True, slots=True)
class QueryRequest:
    """One read-only query as the endpoint received it."""

    query: str
    preference: ResultPreference = field(default_factory=lambda: ResultPreference.named("json"))
    dataset: Dataset = field(default_factory=Dataset)


#: The child's nice increment: a query running flat out on every core yields them to the daemon's
#: API and mission loop (threads started after it inherit it, so every query thread has it).
QUERY_NICENESS = 10


def _serve(conns: list[Connection], database_url: str, projection_path: str) -> None:
    """The child: fold the log, then answer requests on every pipe (a thread each) until they close."""
    from orchestrator.knowledge.projection import Projection
    from orchestrator.store import open_store

    with contextlib.suppress(OSError):  # not allowed here: queries compete with the daemon as equals
        os.nice(QUERY_NICENESS)
    try:
        event_store = open_store(database_url)
        projection = Projection(projection_path)
        projection.catch_up(event_store)
    except OrchestratorError as exc:
        conns[0].send(("error", str(exc)))
        return
    # Keep folding new events while idle, so a query rarely waits for a catch-up.
    stop = threading.Event()
    follower = threading.Thread(target=_follow, args=(projection, event_store, stop), daemon=True)
    follower.start()
    answering = [threading.Thread(target=_answer, args=(c, projection, event_store), daemon=True) for c in conns]
    for thread in answering:
        thread.start()
    conns[0].send(("ready", b"", ""))
    for thread in answering:
        thread.join()
    stop.set()


def _answer(conn: Connection, projection, event_store) -> None:
    from orchestrator.knowledge.sparql import run_query

    while True:
        try:
            request: QueryRequest = conn.recv()
        except (EOFError, OSError):
            return
        try:
            projection.catch_up(event_store)
            out = run_query(projection.store, request.query, request.preference, request.dataset)
            reply: tuple = ("ok", out.body, out.media_type)
        except QuerySyntaxError as exc:
            reply = ("syntax", str(exc))
        except UpdateNotAllowed as exc:
            reply = ("update", str(exc))
        except DatasetError as exc:
            reply = ("dataset", str(exc))
        except MalformedAccept as exc:
            reply = ("accept", str(exc))
        except NotAcceptable as exc:
            reply = ("unacceptable", str(exc))
        except OrchestratorError as exc:
            reply = ("error", str(exc))
        try:
            conn.send(reply)
        except (OSError, ValueError):
            return


def _follow(projection, event_store, stop: threading.Event) -> None:
    try:
        ride_out(lambda: projection.follow(event_store, stop), what="projection", stop=stop)
    except OrchestratorError:
        pass  # the next query's own catch-up reports the problem to the caller


class _Child:
    """One child process and the parent's end of its pipes (one per slot)."""

    def __init__(self, process: multiprocessing.process.BaseProcess, conns: list[Connection]) -> None:
        self.process = process
        self.conns = conns
        #: Set when it was killed because a query ran out of time (the others may be sent again).
        self.killed_for_timeout = False

    def kill(self) -> None:
        self.process.kill()
        self.process.join(10)
        for conn in self.conns:
            conn.close()


class QueryWorker:
    """Runs read-only queries on the projection of `database_url`, each within `timeout` seconds.

    At most `concurrency` run at once, at most `queue` more wait; `submit` raises QueueFull
    beyond that. Thread-safe.
    """

    def __init__(
        self,
        database_url: str,
        projection_path: str | Path,
        *,
        timeout: float = 10.0,
        concurrency: int = 2,
        queue: int = 16,
        start_timeout: float = 120.0,
    ) -> None:
        if concurrency < 1 or queue < 0:
            raise ValueError(f"concurrency {concurrency} must be >= 1 and queue {queue} >= 0")
        self.database_url = database_url
        self.projection_path = str(projection_path)
        self.timeout = timeout
        self.concurrency = concurrency
        self.queue = queue
        self.start_timeout = start_timeout
        self._child_lock = threading.Lock()
        self._child: _Child | None = None
        self._admit_lock = threading.Lock()
        self._in_flight = 0
        self._closed = False
        self._slots = itertools.count()
        self._slot = threading.local()
        self._pool: ThreadPoolExecutor | None = None
        self._futures: set[Future] = set()
        #: Counters for metrics and tests.
        self.restarts = 0
        self.timeouts = 0
        self.rejected = 0

    # -- the child ---------------------------------------------------------------------

    def _start(self) -> _Child:
        context = multiprocessing.get_context("spawn")
        pipes = [context.Pipe() for _ in range(self.concurrency)]
        process = context.Process(
            target=_serve,
            args=([child for _, child in pipes], self.database_url, self.projection_path),
            daemon=True,
            name="amrorch-sparql-child",
        )
        process.start()
        for _, child_end in pipes:
            child_end.close()
        parents = [parent for parent, _ in pipes]
        child = _Child(process, parents)
        if not parents[0].poll(self.start_timeout):
            child.kill()
            raise StoreError(f"SPARQL query worker did not start within {self.start_timeout}s")
        try:
            kind, *rest = parents[0].recv()
        except (EOFError, OSError):
            child.kill()
            raise StoreError("SPARQL query worker exited while starting") from None
        if kind != "ready":
            child.kill()
            raise StoreError(f"SPARQL query worker could not start: {rest[0]}")
        return child

    def _current_child(self) -> _Child:
        with self._child_lock:
            if self._closed:
                raise QueryCancelled("the SPARQL endpoint is shutting down")
            if self._child is None:
                self._child = self._start()
            return self._child

    def _retire(self, child: _Child, *, for_timeout: bool) -> None:
        with self._child_lock:
            if self._child is child:
                self._child = None
                child.killed_for_timeout = for_timeout
                child.kill()
                self.restarts += 1

    def start(self) -> None:
        """Start the child now (it folds the log first), so a problem shows before serving."""
        self._current_child()

    # -- queries ---------------------------------------------------------------------

    def submit(
        self, request: QueryRequest, via: Callable[[QueryRequest], QueryOutput] | None = None
    ) -> Future[QueryOutput]:
        """Queue `request`; the Future resolves on this worker's threads. Raises QueueFull at once when full.

        `via` answers in place of the child (a daemon without the projection forwards the query).
        """
        if is_update(request.query):
            raise UpdateNotAllowed("SPARQL UPDATE is not allowed: this endpoint is read-only")
        with self._admit_lock:
            if self._closed:
                raise QueryCancelled("the SPARQL endpoint is shutting down")
            if self._in_flight >= self.concurrency + self.queue:
                self.rejected += 1
                raise QueueFull(
                    f"{self._in_flight} SPARQL queries are running or waiting (limit "
                    f"{self.concurrency} running + {self.queue} waiting); retry later",
                    self.retry_after,
                )
            self._in_flight += 1
            if self._pool is None:
                self._pool = ThreadPoolExecutor(self.concurrency, "amrorch-sparql", initializer=self._take_slot)
            pool = self._pool
        future = pool.submit(via or self.execute, request)
        with self._admit_lock:
            self._futures.add(future)
        future.add_done_callback(self._release)
        return future

    @property
    def retry_after(self) -> int:
        """Seconds after which a slot is surely free again: the longest a query may run."""
        return max(1, math.ceil(self.timeout))

    @property
    def in_flight(self) -> int:
        return self._in_flight

    def _take_slot(self) -> None:
        self._slot.index = next(self._slots)

    def _release(self, future: Future) -> None:
        with self._admit_lock:
            self._in_flight -= 1
            self._futures.discard(future)

    def run(self, query: str, fmt: str | ResultPreference = "json", dataset: Dataset | None = None) -> QueryOutput:
        """Submit and wait: the serialised answer, or the error the query met."""
        preference = ResultPreference.named(fmt) if isinstance(fmt, str) else fmt
        return self.submit(QueryRequest(query, preference, dataset or Dataset())).result()

    def execute(self, request: QueryRequest) -> QueryOutput:
        """Answer `request` in the child, on one of this worker's threads (what `submit` runs)."""
        slot = getattr(self._slot, "index", None)
        if slot is None:
            raise RuntimeError("QueryWorker.execute runs on the worker's own threads: use submit or run")
        for _ in range(_RESENDS + 1):
            child = self._current_child()
            conn = child.conns[slot]
            # Each run gets the whole time limit, counted from its start in a running child (not
            # from a child's start-up, nor from an earlier run cut short by another query).
            limit = self.timeout if self.timeout > 0 else None
            try:
                conn.send(request)
                ready = conn.poll(limit)
                reply = conn.recv() if ready else None
            except (EOFError, OSError, ValueError):
                # The child died: killed for another query's time limit (send this one again), or crashed.
                if self._closed:
                    raise QueryCancelled("the SPARQL endpoint shut down while the query ran") from None
                if child.killed_for_timeout:
                    continue
                self._retire(child, for_timeout=False)
                raise StoreError("SPARQL query worker died while answering") from None
            if reply is None:
                self.timeouts += 1
                self._retire(child, for_timeout=True)
                raise QueryTimedOut(f"query cancelled: it ran longer than {self.timeout:g}s")
            kind, *rest = reply
            if kind == "ok":
                return QueryOutput(rest[0], rest[1])
            raise _ERRORS[kind](rest[0])
        raise QueryTimedOut("query cancelled: the worker restarted too often while it waited")

    def close(self, grace: float = 0.0) -> None:
        """Refuse new queries, drop the waiting ones, give running ones `grace` seconds, then stop the child."""
        with self._admit_lock:
            self._closed = True
            pool, running = self._pool, list(self._futures)
        if pool is not None:
            pool.shutdown(wait=False, cancel_futures=True)
        if running and grace > 0:
            wait(running, timeout=grace)
        with self._child_lock:
            child, self._child = self._child, None
        if child is not None:
            child.kill()

    def stop_child(self) -> None:
        """Stop the child and let go of the projection (queries running in it fail); the next query starts one."""
        with self._child_lock:
            child, self._child = self._child, None
        if child is not None:
            child.kill()
