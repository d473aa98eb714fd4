"""Prometheus metrics of the daemon: mission and recovery counts from the board, append latency, ticks.

`TimedStore` wraps an event store to time every append; `service_registry`
builds a registry whose collectors read the board and the worker at scrape
time. It exposes numbers; it decides nothing.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator, Sequence

from prometheus_client import CollectorRegistry, Histogram
from prometheus_client.core import CounterMetricFamily, GaugeMetricFamily
from prometheus_client.registry import Collector

from orchestrator.events import Event
from orchestrator.runtime.worker import WorkerStats
from orchestrator.service.views import MissionBoard
from orchestrator.store import RETRIES, EventStore, Fence, NewEvent, RecordedEvent, StoreStats, StreamAppend
from orchestrator.store.retry import ride_out

_LATENCY_BUCKETS = (0.0005, 0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5)


class TimedStore(EventStore):
    """An EventStore that records each append's duration in `histogram`; otherwise the wrapped store."""

    def __init__(self, inner: EventStore, histogram: Histogram) -> None:
        self.inner = inner
        self.histogram = histogram
        self.url_for_display = inner.url_for_display

    def append(
        self,
        stream_id: str,
        events: Sequence[Event | NewEvent],
        expected_version: int,
        command_id: str | None = None,
        *,
        correlation_id: str | None = None,
        causation_id: int | None = None,
        sim_time: float | None = None,
        fence: Fence | None = None,
    ) -> list[int]:
        started = time.perf_counter()
        try:
            return self.inner.append(
                stream_id,
                events,
                expected_version,
                command_id,
                correlation_id=correlation_id,
                causation_id=causation_id,
                sim_time=sim_time,
                fence=fence,
            )
        finally:
            self.histogram.observe(time.perf_counter() - started)

    def append_batch(
        self,
        items: Sequence[StreamAppend | tuple[str, int, Sequence[Event | NewEvent]]],
        *,
        fence: Fence | None = None,
        command_id: str | None = None,
        correlation_id: str | None = None,
        causation_id: int | None = None,
        sim_time: float | None = None,
    ) -> list[list[int]]:
        started = time.perf_counter()
        try:
            return self.inner.append_batch(
                items,
                fence=fence,
                command_id=command_id,
                correlation_id=correlation_id,
                causation_id=causation_id,
                sim_time=sim_time,
            )
        finally:
            self.histogram.observe(time.perf_counter() - started)

    def read_stream(self, stream_id: str, from_version: int = 1, *, decode: bool = True) -> list[RecordedEvent]:
        return self.inner.read_stream(stream_id, from_version, decode=decode)

    def read_all(self, from_position: int = 1, limit: int | None = None, *, decode: bool = True) -> list[RecordedEvent]:
        return self.inner.read_all(from_position, limit, decode=decode)

    def stream_version(self, stream_id: str) -> int:
        return self.inner.stream_version(stream_id)

    def last_position(self) -> int:
        return self.inner.last_position()

    def stream_ids(self, prefix: str = "") -> list[str]:
        return self.inner.stream_ids(prefix)

    def stats(self) -> StoreStats:
        return self.inner.stats()

    def wait_for_events(self, after_position: int, timeout: float) -> None:
        self.inner.wait_for_events(after_position, timeout)

    def close(self) -> None:
        self.inner.close()


class _ServiceCollector(Collector):
    def __init__(self, board: MissionBoard, worker: WorkerStats | None) -> None:
        self.board = board
        self.worker = worker

    def collect(self) -> Iterator:
        by_state, by_kind, by_strategy = self.board.counts()
        missions = GaugeMetricFamily("amrorch_missions", "Missions by state, folded from the log.", labels=["state"])
        for state, n in by_state.items():
            missions.add_metric([state], n)
        yield missions
        failures = CounterMetricFamily("amrorch_failures", "Detected failures by kind.", labels=["kind"])
        for kind, n in sorted(by_kind.items()):
            failures.add_metric([kind], n)
        yield failures
        recoveries = CounterMetricFamily(
            "amrorch_recovery_decisions", "Recovery decisions by strategy.", labels=["strategy"]
        )
        for strategy, n in sorted(by_strategy.items()):
            recoveries.add_metric([strategy], n)
        yield recoveries
        retries, given_up = RETRIES.snapshot()
        retried = CounterMetricFamily(
            "amrorch_store_retries", "Store operations retried while the database was away.", labels=["operation"]
        )
        for operation, n in retries.items():
            retried.add_metric([operation], n)
        yield retried
        abandoned = CounterMetricFamily(
            "amrorch_store_retries_exhausted", "Store operations that gave up retrying.", labels=["operation"]
        )
        for operation, n in given_up.items():
            abandoned.add_metric([operation], n)
        yield abandoned
        yield GaugeMetricFamily(
            "amrorch_log_position", "Newest log position the board has folded.", value=self.board.position
        )
        if self.worker is not None:
            yield CounterMetricFamily("amrorch_ticks", "Mission ticks driven by this worker.", value=self.worker.ticks)
            yield GaugeMetricFamily(
                "amrorch_tick_rate", "Mission ticks per wall second (last second).", value=self.worker.tick_rate
            )
            yield GaugeMetricFamily(
                "amrorch_missions_driven", "Missions this worker is driving now.", value=self.worker.running
            )
            yield CounterMetricFamily(
                "amrorch_missions_resumed",
                "Missions this worker resumed from the log.",
                value=self.worker.missions_resumed,
            )
            yield CounterMetricFamily(
                "amrorch_leases_lost",
                "Leases (world, missions) this worker lost to another.",
                value=self.worker.leases_lost,
            )


def append_histogram(registry: CollectorRegistry) -> Histogram:
    return Histogram(
        "amrorch_append_seconds", "Event store append latency.", registry=registry, buckets=_LATENCY_BUCKETS
    )


def register_service_metrics(registry: CollectorRegistry, board: MissionBoard, worker: WorkerStats | None) -> None:
    """Add the board's and the worker's numbers to `registry`."""
    registry.register(_ServiceCollector(board, worker))


def follow_log(store: EventStore, board: MissionBoard, stop: threading.Event) -> None:
    """Fold the log into `board` until `stop` is set (the API's read model); an outage is waited out and
    the fold goes on after the last position it took in."""

    def follow() -> None:
        for recorded in store.subscribe(board.position + 1, stop=stop, decode=False, idle_timeout=0.2):
            board.apply((recorded,))

    ride_out(follow, what="read model", stop=stop)
