"""Several writer processes and one live subscriber: every event once, in order, no gaps."""

from __future__ import annotations

import multiprocessing
import os
import signal
import threading
import time
from collections import Counter

import pytest
import sqlalchemy as sa

from orchestrator.store import open_store
from tests.store.workers import SHARED_STREAMS, append_batches_forever, append_with_retries

WRITERS = 4
PER_WRITER = 2_500


def _run_writers_with_subscriber(url: str) -> None:
    with open_store(url) as store:
        seen: list[int] = []
        stop = threading.Event()

        def subscribe() -> None:
            for recorded in store.subscribe(1, stop=stop, idle_timeout=0.2, batch_size=500):
                seen.append(recorded.position)
                if len(seen) >= WRITERS * PER_WRITER:
                    stop.set()

        reader = threading.Thread(target=subscribe)
        reader.start()
        ctx = multiprocessing.get_context("spawn")
        with ctx.Pool(WRITERS) as pool:
            retries = pool.starmap(append_with_retries, [(url, w, PER_WRITER, 1000 + w) for w in range(WRITERS)])
        reader.join(timeout=120)
        stop.set()
        assert not reader.is_alive()

        assert len(seen) == WRITERS * PER_WRITER
        assert seen == list(range(1, WRITERS * PER_WRITER + 1))  # increasing, none missing or twice
        assert sum(retries) > 0, "the writers never collided; the test did not exercise concurrency"
        for stream in SHARED_STREAMS:
            versions = [r.stream_version for r in store.read_stream(stream, decode=False)]
            assert versions == list(range(1, len(versions) + 1))
        per_writer = Counter(r.event.robot for r in store.read_all())
        assert per_writer == {f"w{w}": PER_WRITER for w in range(WRITERS)}


@pytest.mark.slow
def test_concurrent_writers_on_sqlite(sqlite_url):
    _run_writers_with_subscriber(sqlite_url)


@pytest.mark.slow
def test_concurrent_writers_on_postgres(pg_url):
    _run_writers_with_subscriber(pg_url)


def _kill_mid_append(url: str, rounds: int = 3, batch_size: int = 50) -> None:
    with open_store(url) as store:
        ctx = multiprocessing.get_context("spawn")
        for round_ in range(rounds):
            child = ctx.Process(target=append_batches_forever, args=(url, batch_size))
            child.start()
            deadline = time.monotonic() + 60
            start = store.last_position()
            while store.last_position() < start + 5 * batch_size and time.monotonic() < deadline:
                time.sleep(0.01)
            time.sleep(0.013 * (round_ + 1))  # land the kill at different points of a batch
            os.kill(child.pid, signal.SIGKILL)
            child.join()
            # The next child restarts numbering; its command ids repeat and are answered
            # idempotently, so only whole, never-seen batches are added.
        with store.engine.connect() as conn:
            sizes = conn.execute(sa.text("SELECT command_id, count(*) FROM events GROUP BY command_id")).all()
            positions = [p for (p,) in conn.execute(sa.text("SELECT position FROM events ORDER BY position"))]
        assert sizes, "the child never appended"
        assert all(count == batch_size for _, count in sizes), sizes
        assert positions == list(range(1, len(positions) + 1))


@pytest.mark.slow
def test_killed_writer_leaves_no_partial_batch_on_sqlite(sqlite_url):
    _kill_mid_append(sqlite_url)


@pytest.mark.slow
def test_killed_writer_leaves_no_partial_batch_on_postgres(pg_url):
    _kill_mid_append(pg_url)
