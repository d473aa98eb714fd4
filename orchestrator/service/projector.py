"""The projector role: one daemon a projection directory answers `/sparql` from it; the others forward.

The on-disk pyoxigraph store admits one process. Daemons that share a projection
directory (several `amrorch serve` on one host and one database) lease the role
`projector:<host>:<directory>`; the holder runs queries in its QueryWorker child, which
owns the store and follows the log. A daemon without the role forwards each query
to the holder's `/sparql` (the address in the lease row) and relays the answer.

Forwarding, not a read-only copy: pyoxigraph's `Store.read_only` is undefined
behaviour while another process writes the store; a `backup` snapshot is a copy
as of one moment that each daemon would have to refresh (and answers lag); and a
private projection per daemon would fold the whole log again in each (about
9k events/s) and hold it twice on disk. A forwarded query costs one loopback HTTP round trip. When the holder dies
its lease expires and the next daemon to renew takes the role and starts its own
QueryWorker on the same directory (the projection resumes from its checkpoint).
Daemons whose projection directories differ (other hosts) each hold their own.
"""

from __future__ import annotations

import socket
import threading
from collections.abc import Callable
from concurrent.futures import Future
from pathlib import Path

import httpx

from orchestrator.errors import OrchestratorError, StoreError
from orchestrator.knowledge.query_worker import QueryRequest, QueryWorker
from orchestrator.knowledge.sparql import (
    NotAcceptable,
    QueryOutput,
    QuerySyntaxError,
    QueryTimedOut,
    ResultPreference,
    UpdateNotAllowed,
)
from orchestrator.log import get_logger
from orchestrator.store import EventStore
from orchestrator.store.leases import LeaseTable

log = get_logger("service.projector")


def dict_of_lists(pairs: list[tuple[str, str]]) -> dict[str, list[str]]:
    """Form fields as httpx takes repeated keys."""
    out: dict[str, list[str]] = {}
    for key, value in pairs:
        out.setdefault(key, []).append(value)
    return out


def projector_lease(directory: str | Path) -> str:
    """The lease name of a projection directory (of this host: the store is on its disk)."""
    return f"projector:{socket.gethostname()}:{Path(directory).resolve()}"


class ProjectorRole:
    """A QueryRunner for `/sparql`: the local QueryWorker while holding the role, else the holder's endpoint."""

    def __init__(
        self,
        store: EventStore,
        worker: QueryWorker,
        holder: str,
        *,
        ttl: float = 10.0,
        token: str = "",
        timeout: float = 10.0,
        address: Callable[[], str | None] = lambda: None,
    ) -> None:
        self.table = LeaseTable(store)
        self.worker = worker
        self.holder = holder
        self.name = projector_lease(worker.projection_path)
        self.ttl = ttl
        self.token = token
        self.timeout = timeout
        #: This daemon's own base URL once it is bound (what the others forward to).
        self.own_address = address
        self.address: str | None = None
        self.epoch: int | None = None  # set while this daemon holds the role
        self._lock = threading.Lock()

    @property
    def holding(self) -> bool:
        return self.epoch is not None

    def maintain(self, address: str) -> None:
        """Take the role if it is free or expired, or renew it; start or stop the local QueryWorker to match."""
        with self._lock:
            self.address = address
            if self.epoch is not None and not self.table.renew(self.holder, {self.name: self.epoch}, self.ttl):
                return
            if self.epoch is not None:
                log.warning("projector.lost", lease=self.name, holder=self.holder)
                self.epoch = None
                self.worker.stop_child()
            taken = self.table.acquire(self.holder, [self.name], self.ttl, address=address)
            if taken:
                self.epoch = taken[0].lease.epoch
                log.info("projector.taken", lease=self.name, holder=self.holder, epoch=self.epoch)
                # Fold the log now rather than in the first query's time, off the renewal's path
                # (a child's start takes longer than a short lease).
                threading.Thread(target=self._warm_up, name="amrorch-projector-warm-up", daemon=True).start()

    def _warm_up(self) -> None:
        try:
            self.worker.start()
        except OrchestratorError as exc:  # the next query starts it again and reports the problem
            log.warning("projector.warm_up_failed", lease=self.name, error=str(exc))

    def release(self) -> None:
        with self._lock:
            if self.epoch is not None:
                self.table.release(self.holder, {self.name: self.epoch})
                self.epoch = None

    def submit(self, request: QueryRequest) -> Future[QueryOutput]:
        """Queue `request` on the local QueryWorker's threads: answered there while holding the role, else forwarded."""
        return self.worker.submit(request, via=self._answer)

    def run(self, query: str, fmt: str = "json") -> QueryOutput:
        """Submit and wait (for callers without an event loop)."""
        return self.submit(QueryRequest(query, ResultPreference.named(fmt))).result()

    def _answer(self, request: QueryRequest) -> QueryOutput:
        address = self.address or self.own_address()
        if not self.holding and address is not None:
            self.maintain(address)  # free or expired: take it now rather than fail the query
        if self.holding:
            return self.worker.execute(request)
        lease = next((x for x in self.table.leases(self.name) if x.name == self.name), None)
        if lease is None or lease.holder is None or not lease.address:
            raise StoreError(f"no daemon holds the SPARQL projection at {self.worker.projection_path} yet; retry")
        return self._forward(lease.address, request)

    def _forward(self, address: str, request: QueryRequest) -> QueryOutput:
        headers = {"Accept": request.preference.accept or "*/*"}
        if self.token:
            headers["Authorization"] = f"Bearer {self.token}"
        form: list[tuple[str, str]] = [("query", request.query)]
        form += [("format", f) for f in request.preference.formats]
        form += [("default-graph-uri", g) for g in request.dataset.default_graphs]
        form += [("named-graph-uri", g) for g in request.dataset.named_graphs]
        try:
            response = httpx.post(
                f"{address}/sparql", data=dict_of_lists(form), headers=headers, timeout=self.timeout + 5
            )
        except httpx.HTTPError as exc:
            raise StoreError(f"the SPARQL projector at {address} did not answer: {exc}") from None
        text = response.text.strip()
        if response.status_code == 200:
            return QueryOutput(response.content, response.headers.get("content-type", "application/octet-stream"))
        if response.status_code == 400:
            raise QuerySyntaxError(text)
        if response.status_code == 403:
            raise UpdateNotAllowed(text)
        if response.status_code == 406:
            raise NotAcceptable(text)
        if response.status_code == 503 and "Retry-After" in response.headers:
            raise StoreError(text)
        if response.status_code == 503:
            raise QueryTimedOut(text)
        raise StoreError(f"the SPARQL projector at {address} answered {response.status_code}: {text}")

    def close(self) -> None:
        self.release()
        self.worker.close()


__all__ = ["ProjectorRole", "projector_lease"]
