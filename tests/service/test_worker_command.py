"""`amrorch worker`: refuses a bad configuration by name, and stops on SIGTERM with exit 0 and WorkerStopped."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from orchestrator.store import open_store
from tests.service.conftest import wait_for

AMRORCH = str(Path(sys.executable).parent / "amrorch")


@pytest.mark.parametrize(
    ("args", "env", "message"),
    [
        (["--fleet", "sim:nope"], {}, "fleet.source sim:nope: scenario 'nope'"),
        ([], {"AMRORCH_WORKERS_HEARTBEAT": "20"}, "workers.heartbeat 20.0: must be > 0 and at most half"),
        ([], {"AMRORCH_WORKERS_LEASE_TTL": "soon"}, "AMRORCH_WORKERS_LEASE_TTL: expected float, got 'soon'"),
    ],
)
def test_a_bad_configuration_is_refused_by_name(sqlite_url, args, env, message):
    done = subprocess.run(
        [AMRORCH, "worker", "--db", sqlite_url, *args],
        env=dict(os.environ, **env),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 2 and message in done.stderr, done.stderr


def test_sigterm_stops_the_worker_with_exit_0_and_records_it(sqlite_url):
    process = subprocess.Popen(
        [AMRORCH, "worker", "--db", sqlite_url, "--id", "w-term"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
    )
    try:
        with open_store(sqlite_url) as store:
            wait_for(lambda: store.stream_version("system") >= 1, timeout=60)
            process.send_signal(signal.SIGTERM)
            _, stderr = process.communicate(timeout=30)
            kinds = [(r.event_type, r.event.worker_id) for r in store.read_stream("system")]
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 0, stderr.decode()[-2000:]
    assert kinds[0] == ("WorkerStarted", "w-term") and kinds[-1] == ("WorkerStopped", "w-term")
