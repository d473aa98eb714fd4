"""QueryWorker: a query running beside one that ran out of time is sent again to the fresh child."""

from __future__ import annotations

import time

import pytest

from orchestrator.knowledge.projection import projection_path
from orchestrator.knowledge.query_worker import QueryRequest, QueryWorker
from orchestrator.knowledge.sparql import QueryTimedOut
from tests.knowledge.sparql_server import case_41_log

SLOW = "SELECT (COUNT(*) AS ?n) WHERE { ?a ?b ?c . ?d ?e ?f . ?g ?h ?i . ?j ?k ?l }"
#: A two-way cross product of the projection: seconds, but finite.
MEDIUM = "SELECT (COUNT(*) AS ?n) WHERE { ?a ?b ?c . ?d ?e ?f }"


@pytest.mark.slow
def test_a_query_cut_short_by_another_ones_time_limit_is_answered_by_the_fresh_child(tmp_path):
    url = case_41_log(tmp_path)
    calibrate = QueryWorker(url, projection_path(url), timeout=120)
    try:
        calibrate.start()
        started = time.monotonic()
        expected = calibrate.run(MEDIUM).body
        medium = time.monotonic() - started
    finally:
        calibrate.close()
    timeout = max(4 * medium, 2.0)
    worker = QueryWorker(url, projection_path(url), timeout=timeout, concurrency=2)
    try:
        worker.start()
        slow = worker.submit(QueryRequest(SLOW))
        time.sleep(timeout - medium / 3)  # MEDIUM is still running when SLOW's time runs out
        cut = worker.submit(QueryRequest(MEDIUM))
        with pytest.raises(QueryTimedOut):
            slow.result(timeout=120)
        killed_at = time.monotonic()
        assert not cut.done(), "MEDIUM finished before SLOW was cancelled: nothing was tested"
        assert cut.result(timeout=120).body == expected
        assert worker.restarts == 1 and worker.timeouts == 1
        assert time.monotonic() > killed_at
    finally:
        worker.close()


def test_the_query_child_yields_the_cpu_to_the_daemon(tmp_path):
    """Queries running flat out on every core must not starve the API and the mission loop."""
    import os

    from orchestrator.knowledge.query_worker import QUERY_NICENESS

    url = case_41_log(tmp_path)
    worker = QueryWorker(url, projection_path(url), timeout=30, concurrency=2)
    try:
        worker.start()
        assert worker.run("ASK {}").body
        child = worker._child.process.pid
        ours = os.getpriority(os.PRIO_PROCESS, 0)
        assert os.getpriority(os.PRIO_PROCESS, child) == min(ours + QUERY_NICENESS, 19)
    finally:
        worker.close()
