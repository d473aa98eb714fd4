"""Fast Downward without an interpreter start per task: a resident server process per process.

`ResidentFastDownward(planner)` runs the same configuration as the FastDownward
`planner` and gives the same outcome for the same task -- plan, cost, planner name
and version -- so a PlanProduced cannot tell which one ran (tests/planning/
test_resident.py compares them, down to the translator's output). It saves the
driver's and the translator's interpreter starts and imports, most of a small
task's planning time. Every task runs in a fresh fork of the warm server
(`downward_server.py`), so an answer never depends on what was solved before.
Where the server cannot serve (no fork, it failed to start, a portfolio alias),
the driver runs the task instead. It does not plan anything itself.
"""

from __future__ import annotations

import atexit
import contextlib
import json
import os
import selectors
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from orchestrator.log import get_logger
from orchestrator.planning.downward_server import STDERR_FILE, STDOUT_FILE
from orchestrator.planning.fast_downward import (
    BACKSTOP_GRACE,
    FastDownward,
    deterministic_env,
    downward_dir,
    overall_time_limit,
    version_from_report,
)
from orchestrator.planning.outcomes import PlanningTimeout, PlanOutcome
from orchestrator.planning.problem import PlanningTask

SERVER_SCRIPT = Path(__file__).with_name("downward_server.py")
#: How long the server may take to import the translator and report ready.
STARTUP_TIMEOUT = 60.0
SUPPORTED = os.name == "posix" and hasattr(os, "fork") and hasattr(socket, "AF_UNIX")
log = get_logger("planning.resident")


class ServerUnavailable(Exception):
    """The resident server could not take the task; the driver runs it instead."""


class _NotTaken(ServerUnavailable):
    """The server went away before a handler took the task (nothing ran: try a new server)."""


class BackstopExpired(Exception):
    """The task outlived its wall-clock backstop; its process group was killed."""


@dataclass(frozen=True, slots=True)
class ResidentFastDownward:
    """`planner`'s configuration run by the resident server: same name, same outcomes."""

    planner: FastDownward

    @property
    def name(self) -> str:
        return self.planner.name

    def plan(self, task: PlanningTask, time_limit: float = 60.0, memory_limit_mb: int = 2048) -> PlanOutcome:
        """Run the task in a fork of the resident server; every exit code maps as the driver's does."""
        if not SUPPORTED:
            return self.planner.plan(task, time_limit, memory_limit_mb)
        digest = task.input_hash
        with tempfile.TemporaryDirectory(prefix="amrorch-fd-") as tmp:
            workdir = Path(tmp)
            domain, problem = workdir / "domain.pddl", workdir / "problem.pddl"
            domain.write_text(task.domain_text, encoding="utf-8")
            problem.write_text(task.problem_text, encoding="utf-8")
            request = {
                "workdir": str(workdir),
                "domain": str(domain),
                "problem": str(problem),
                **self.planner.search_request(),
                "time_limit": overall_time_limit(time_limit),
                "memory_limit": memory_limit_mb * 1024 * 1024,
            }
            started = time.monotonic()  # wall time is recorded for the log, never decided on
            try:
                reply, version = SERVER.solve(request, time_limit + BACKSTOP_GRACE)
            except BackstopExpired:
                return PlanningTimeout(self.name, float(time_limit), digest)
            except ServerUnavailable as exc:
                log.warning("resident Fast Downward unavailable, running the driver", reason=str(exc))
                return self.planner.plan(task, time_limit, memory_limit_mb)
            if "unsupported" in reply:
                return self.planner.plan(task, time_limit, memory_limit_mb)
            wall = time.monotonic() - started
            stdout, stderr = _read(workdir / STDOUT_FILE), _read(workdir / STDERR_FILE)
            code = int(reply["exit_code"])
            return self.planner._outcome(code, workdir, stdout, stderr, digest, wall, time_limit, version)


class DownwardServer:
    """This process's resident server: started on first use, again after it died or the process forked."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._proc: subprocess.Popen[bytes] | None = None
        self._owner = 0
        self._socket: Path | None = None
        self._version = ""

    def solve(self, request: dict[str, Any], timeout: float) -> tuple[dict[str, Any], str]:
        """The server's reply to `request` and the Fast Downward version it runs."""
        for _ in range(2):  # a server found dead (or its socket removed) is replaced once
            socket_path, version = self._running()
            conn = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
            try:
                conn.settimeout(STARTUP_TIMEOUT)
                conn.connect(str(socket_path))
            except OSError:
                conn.close()
                self._discard(socket_path)
                continue
            with conn:
                try:
                    return _exchange(conn, request, timeout), version
                except _NotTaken:
                    self._discard(socket_path)
        raise ServerUnavailable("the resident server does not take tasks")

    def stop(self) -> None:
        """Close the server's stdin (it exits and removes its folder) and wait a moment for it."""
        with self._lock:
            proc, socket_path, self._proc, self._socket = self._proc, self._socket, None, None
        if proc is None or self._owner != os.getpid():
            return
        if proc.stdin is not None:
            proc.stdin.close()
        try:
            proc.wait(timeout=2)
        except subprocess.TimeoutExpired:
            _kill(proc)
        if proc.stdout is not None:
            proc.stdout.close()
        if socket_path is not None:
            shutil.rmtree(socket_path.parent, ignore_errors=True)

    @property
    def pid(self) -> int | None:
        """The server's process id while one runs for this process (tests kill it)."""
        proc = self._proc
        return proc.pid if proc is not None and self._owner == os.getpid() and proc.poll() is None else None

    @property
    def folder(self) -> Path | None:
        """The folder of the server's socket and log while one runs for this process."""
        socket_path = self._socket
        return socket_path.parent if socket_path is not None and self._owner == os.getpid() else None

    def _running(self) -> tuple[Path, str]:
        with self._lock:
            proc = self._proc
            if proc is not None and self._owner == os.getpid() and proc.poll() is not None:
                _kill(proc)  # it died: its pipes are closed and its folder removed here
                if self._socket is not None:
                    shutil.rmtree(self._socket.parent, ignore_errors=True)
                self._proc = self._socket = None
            if self._proc is None or self._owner != os.getpid() or self._socket is None:
                self._start()
            assert self._socket is not None
            return self._socket, self._version

    def _discard(self, socket_path: Path) -> None:
        with self._lock:
            proc = self._proc
            if proc is None or self._socket != socket_path:
                return  # another thread already replaced it
            self._proc, self._socket = None, None
        if self._owner == os.getpid():  # a forked child leaves its parent's server alone
            _kill(proc)
            shutil.rmtree(socket_path.parent, ignore_errors=True)  # a killed server cannot

    def _start(self) -> None:
        try:
            folder = Path(tempfile.mkdtemp(prefix="amrorch-fd-server-"))  # 0700: only this user connects
            socket_path = folder / "socket"
            with open(folder / "server.log", "wb") as errors:
                proc = subprocess.Popen(
                    [sys.executable, "-S", "-P", str(SERVER_SCRIPT), str(downward_dir()), str(socket_path)],
                    stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=errors,
                    env=deterministic_env(), start_new_session=True,
                )  # fmt: skip
        except OSError as exc:
            raise ServerUnavailable(f"the resident server could not be started: {exc}") from None
        assert proc.stdout is not None
        line = _read_line(proc.stdout, STARTUP_TIMEOUT)
        try:
            hello = json.loads(line) if line else {}
        except ValueError:
            hello = {}
        if not hello.get("ready"):
            detail = _read(folder / "server.log").strip().splitlines()[-1:] or ["no reply"]
            _kill(proc)
            shutil.rmtree(folder, ignore_errors=True)
            raise ServerUnavailable(f"the resident server did not start: {detail[0]}")
        self._proc, self._owner, self._socket = proc, os.getpid(), socket_path
        self._version = version_from_report(hello["version"])


def _exchange(conn: socket.socket, request: dict[str, Any], timeout: float) -> dict[str, Any]:
    stream = conn.makefile("rwb")
    try:
        stream.write(json.dumps(request).encode() + b"\n")
        stream.flush()
        handler = json.loads(stream.readline() or b"{}").get("pid")
    except OSError as exc:
        raise _NotTaken(f"the resident server connection failed: {exc}") from None
    if handler is None:
        raise _NotTaken("the resident server dropped the task")
    try:
        conn.settimeout(timeout)
        try:
            last = stream.readline()
        except TimeoutError:
            with contextlib.suppress(OSError):
                os.killpg(handler, signal.SIGKILL)
            raise BackstopExpired from None
    except OSError as exc:
        raise ServerUnavailable(f"the resident server connection failed: {exc}") from None
    if not last:
        raise ServerUnavailable("the task's process ended without a reply")
    return json.loads(last)


def _read_line(stream: IO[bytes], timeout: float) -> bytes:
    with selectors.DefaultSelector() as selector:
        selector.register(stream, selectors.EVENT_READ)
        if not selector.select(timeout):
            return b""
    return stream.readline()


def _read(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8", errors="replace")
    except OSError:
        return ""


def _kill(proc: subprocess.Popen[bytes]) -> None:
    """Kill the server's process group if it still runs (until reaped, its id cannot be reused)."""
    if proc.poll() is None:
        with contextlib.suppress(OSError):
            os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    for stream in (proc.stdin, proc.stdout):
        if stream is not None:
            stream.close()


SERVER = DownwardServer()
atexit.register(SERVER.stop)
