"""A stream that has ended takes nothing more, also when several writers race to end it."""

from __future__ import annotations

import threading

import pytest

from orchestrator.errors import StreamEnded
from orchestrator.events import MissionAborted, MissionCompleted
from orchestrator.store import ANY_VERSION, NO_STREAM, open_store
from tests.store.contract import ping

STREAMS = 12
RACERS = 4


def test_racing_writers_end_a_stream_once(any_url) -> None:
    """Each stream gets one end event however its racers interleave; the others get StreamEnded."""
    with open_store(any_url) as store:
        for s in range(STREAMS):
            store.append(f"mission-m{s}", [ping(s)], NO_STREAM)
        refused: list[StreamEnded] = []
        failures: list[BaseException] = []
        lock = threading.Lock()

        def race(racer: int, barrier: threading.Barrier) -> None:
            for s in range(STREAMS):
                barrier.wait(timeout=60)
                end = MissionCompleted(f"m{s}") if racer % 2 else MissionAborted(f"m{s}", f"racer {racer}")
                try:
                    # half of them append an ordinary event first, in the same transaction
                    events = [ping(100 + racer), end] if racer < 2 else [end]
                    store.append(f"mission-m{s}", events, ANY_VERSION)
                except StreamEnded as exc:
                    with lock:
                        refused.append(exc)
                except BaseException as exc:  # pragma: no cover - reported below
                    with lock:
                        failures.append(exc)

        barrier = threading.Barrier(RACERS)
        threads = [threading.Thread(target=race, args=(r, barrier)) for r in range(RACERS)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(120)
        assert not failures, failures
        assert len(refused) == STREAMS * (RACERS - 1)
        for s in range(STREAMS):
            records = store.read_stream(f"mission-m{s}")
            ends = [r for r in records if r.event_type in ("MissionCompleted", "MissionAborted")]
            assert len(ends) == 1 and records[-1].event_type in ("MissionCompleted", "MissionAborted")
            assert [r.stream_version for r in records] == list(range(1, len(records) + 1))
        assert {e.stream_id for e in refused} == {f"mission-m{s}" for s in range(STREAMS)}


def test_two_store_instances_cannot_end_a_stream_twice(any_url) -> None:
    """Two store instances (as two workers hold) see each other's end event inside the append."""
    with open_store(any_url) as first, open_store(any_url, upgrade=False) as second:
        first.append("mission-m1", [ping(1)], NO_STREAM)
        second.append("mission-m1", [MissionCompleted("m1")], 1)
        with pytest.raises(StreamEnded, match="ended with MissionCompleted at position 2"):
            first.append("mission-m1", [MissionAborted("m1", "stale view")], 1)
        with pytest.raises(StreamEnded):
            first.append_batch([("robot-r1", NO_STREAM, [ping(2)]), ("mission-m1", ANY_VERSION, [ping(3)])])
        assert first.last_position() == 2
