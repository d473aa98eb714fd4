"""A PostgreSQL restart under a writer: appends retried with command ids land once, nothing half-written.

The shared server is never touched: this starts a private cluster (initdb + pg_ctl, trust auth)
in a temporary folder on a free port, as the `postgres` system user (the server refuses root).
"""

from __future__ import annotations

import glob
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import pytest

from orchestrator.errors import StoreUnavailable
from orchestrator.store import Backoff, open_store, retry_unavailable
from orchestrator.store.retry import RetryCounter
from tests.store.contract import ping

_BIN = sorted(glob.glob("/usr/lib/postgresql/*/bin"))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class PrivateCluster:
    """A throwaway PostgreSQL cluster: `start`, `stop(mode)`, `restart(mode)`."""

    def __init__(self, root: Path) -> None:
        self.data = root / "data"
        self.port = _free_port()
        self.log = root / "server.log"
        self.url = f"postgresql+psycopg://postgres@127.0.0.1:{self.port}/postgres"
        root.chmod(0o777)
        self._run("initdb", "-D", str(self.data), "-A", "trust", "-U", "postgres", "--no-sync")

    def _run(self, tool: str, *args: str) -> None:
        command = [os.path.join(_BIN[-1], tool), *args]
        if os.geteuid() == 0:
            command = ["runuser", "-u", "postgres", "--", *command]
        subprocess.run(command, check=True, capture_output=True, timeout=120)

    def _ctl(self, *args: str) -> None:
        self._run("pg_ctl", "-D", str(self.data), "-l", str(self.log), "-w", "-t", "60", *args)

    def start(self) -> None:
        self._ctl("-o", f"-p {self.port} -k /tmp -c listen_addresses=127.0.0.1 -c fsync=off", "start")

    def stop(self, mode: str = "fast") -> None:
        self._ctl("-m", mode, "stop")


@pytest.fixture
def cluster():
    if not _BIN or not shutil.which("runuser"):
        pytest.fail("PostgreSQL server binaries (/usr/lib/postgresql/*/bin) are needed for this test")
    # Not under pytest's tmp_path: that is private to root, and the server runs as `postgres`.
    root = Path(tempfile.mkdtemp(prefix="amrorch-pg-"))
    try:
        cluster = PrivateCluster(root)
        cluster.start()
        try:
            yield cluster
        finally:
            try:
                cluster.stop("immediate")
            except subprocess.CalledProcessError:
                pass  # already stopped by the test
    finally:
        shutil.rmtree(root, ignore_errors=True)


@pytest.mark.slow
def test_appends_ride_out_two_restarts_and_land_once(cluster) -> None:
    batches = 120
    counter = RetryCounter()
    with open_store(cluster.url) as store:
        done = threading.Event()
        errors: list[BaseException] = []

        def writer() -> None:
            try:
                for n in range(batches):
                    items = [(f"mission-m{n % 4}", -1, [ping(n), ping(n + 1000)]), ("world", -1, [ping(n + 2000)])]
                    retry_unavailable(
                        lambda items=items, n=n: store.append_batch(items, command_id=f"tick-{n}"),
                        what="append_batch",
                        backoff=Backoff(attempts=40, initial=0.05, maximum=0.5),
                        counter=counter,
                    )
                    time.sleep(0.01)
            except BaseException as exc:
                errors.append(exc)
            finally:
                done.set()

        thread = threading.Thread(target=writer)
        thread.start()
        while store.last_position() < 60 and not done.is_set():
            time.sleep(0.02)
        cluster.stop("immediate")  # a crash: no shutdown checkpoint, clients cut off
        time.sleep(1.0)
        cluster.start()
        while store.last_position() < 200 and not done.is_set():
            time.sleep(0.05)
        cluster.stop("fast")  # an orderly restart
        time.sleep(0.5)
        cluster.start()
        thread.join(120)
        assert not errors, errors
        assert counter.total > 0, "the writer never had to retry: the restarts missed it"
        records = store.read_all(decode=False)
        assert [r.position for r in records] == list(range(1, len(records) + 1))
        per_command: dict[str, int] = {}
        for r in records:
            per_command[r.command_id] = per_command.get(r.command_id, 0) + 1
        assert per_command == {f"tick-{n}": 3 for n in range(batches)}


@pytest.mark.slow
def test_open_store_while_the_server_is_down_is_one_line(cluster) -> None:
    cluster.stop("fast")
    with pytest.raises(StoreUnavailable) as caught:
        open_store(cluster.url)
    assert str(caught.value).startswith(f"cannot connect to postgresql+psycopg://postgres@127.0.0.1:{cluster.port}/")
    assert "\n" not in str(caught.value)


@pytest.mark.slow
def test_a_worker_started_while_the_server_is_down_comes_up_once_it_is_back(cluster, tmp_path) -> None:
    cluster.stop("fast")
    log = tmp_path / "w1.log"
    env = dict(os.environ, AMRORCH_FLEET_SOURCE="sim:lab", AMRORCH_LOG_FORMAT="json", AMRORCH_LOG_LEVEL="info")
    with open(log, "wb") as out:
        worker = subprocess.Popen(
            [str(Path(sys.executable).parent / "amrorch"), "worker", "--db", cluster.url, "--id", "w1"],
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=out,
        )
    try:
        # Until it has tried and is retrying (its start-up imports take seconds on a loaded machine).
        deadline = time.monotonic() + 60
        while '"store.retry"' not in log.read_text() and time.monotonic() < deadline and worker.poll() is None:
            time.sleep(0.2)
        time.sleep(1.0)
        assert worker.poll() is None, log.read_text()  # it waits for the database, it does not exit
        assert '"store.retry"' in log.read_text() and "open the event store" in log.read_text(), log.read_text()
        cluster.start()
        deadline = time.monotonic() + 60
        while '"worker.started"' not in log.read_text() and time.monotonic() < deadline:
            time.sleep(0.2)
        assert '"worker.started"' in log.read_text(), log.read_text()
    finally:
        worker.send_signal(signal.SIGTERM)
        code = worker.wait(60)
    text = log.read_text()
    assert code == 0, text
    assert '"store.retry"' in text and "open the event store" in text
