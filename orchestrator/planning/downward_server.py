"""The resident Fast Downward process: warm once, then a fresh fork of itself for every task.

`resident.py` starts it as `python -S -P downward_server.py DOWNWARD_DIR SOCKET` with
PYTHONHASHSEED=0 (what the driver's translator runs under). It imports the wheel's
translator and driver modules once, then serves each connection on the Unix socket in
a forked child, so no task sees what another left behind: the child runs the
translator's own `__main__` in a further child under the driver's CPU and memory
limits, then the search binary, in the order and with the exit-code rules of
`fast-downward.py`, and answers with the exit code the driver would have given.
Standard library and the wheel's modules only (it runs without site-packages). It is
no general driver: no portfolios (it says so and the caller runs the driver), no validate.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import runpy
import selectors
import shutil
import signal
import socket
import subprocess
import sys
import traceback
from pathlib import Path

#: Both components write here, in the task's working directory, as the driver's shared stdout would.
STDOUT_FILE = "components.out"
STDERR_FILE = "components.err"
SAS_FILE = "output.sas"
PLAN_FILE = "plan"


def main(argv: list[str]) -> int:
    downward = Path(argv[1])
    socket_path = Path(argv[2])
    sys.path[:0] = [str(downward / "builds" / "release" / "bin"), str(downward)]
    import fast_downward.translate.main  # noqa: F401  (the translator, imported once for every fork)
    from driver import aliases, call, limits, returncodes, run_components

    fd = _Driver(aliases, call, limits, returncodes, downward / "builds" / "release" / "bin" / "downward")
    version = io.StringIO()
    with contextlib.redirect_stdout(version):
        run_components.report_version("release")
    listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    listener.bind(str(socket_path))
    listener.listen(64)
    signal.signal(signal.SIGCHLD, signal.SIG_IGN)  # handlers are reaped by the kernel
    sys.stdout.write(json.dumps({"ready": True, "version": version.getvalue().splitlines()}) + "\n")
    sys.stdout.flush()
    os.dup2(os.open(os.devnull, os.O_WRONLY), 1)  # nothing else goes to the pipe nobody reads now
    selector = selectors.DefaultSelector()
    selector.register(listener, selectors.EVENT_READ)
    selector.register(sys.stdin.fileno(), selectors.EVENT_READ)
    try:
        while True:
            for key, _ in selector.select():
                if key.fileobj is listener:
                    conn, _ = listener.accept()
                    if os.fork() == 0:
                        selector.close()
                        listener.close()
                        signal.signal(signal.SIGCHLD, signal.SIG_DFL)
                        os.setsid()  # the caller kills this group on its wall-clock backstop
                        code = 0
                        try:
                            fd.serve(conn)
                        except BaseException:
                            traceback.print_exc()
                            code = 1
                        finally:
                            sys.stderr.flush()
                            os._exit(code)
                    conn.close()
                elif not os.read(sys.stdin.fileno(), 4096):
                    return 0  # the owning process closed our stdin: it is gone or done with us
    finally:
        listener.close()
        shutil.rmtree(socket_path.parent, ignore_errors=True)


class _Driver:
    """The driver's sequence for one task (`driver/main.py`, `driver/run_components.py`)."""

    def __init__(self, aliases, call, limits, returncodes, search_binary: Path) -> None:
        self.aliases, self.call, self.limits, self.codes = aliases, call, limits, returncodes
        self.search_binary = search_binary

    def serve(self, conn: socket.socket) -> None:
        stream = conn.makefile("rwb")
        request = json.loads(stream.readline())
        stream.write(json.dumps({"pid": os.getpid()}).encode() + b"\n")
        stream.flush()
        reply = self.solve(request)
        reply["cpu_time"] = sum(os.times()[:4])  # this fork's and its components' (for benchmarks)
        stream.write(json.dumps(reply).encode() + b"\n")
        stream.flush()

    def solve(self, request: dict) -> dict:
        workdir = Path(request["workdir"])
        os.chdir(workdir)
        search_options = self.search_options(request)
        if isinstance(search_options, dict):
            return search_options
        overall_time, memory = int(request["time_limit"]), int(request["memory_limit"])
        out = os.open(workdir / STDOUT_FILE, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
        err = os.open(workdir / STDERR_FILE, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
        translated = self.translate(request, overall_time, memory, out, err)
        if translated != 0:
            return {"exit_code": translated, "component": "translate"}
        time_limit = self.limits.get_time_limit(None, overall_time)
        with open(SAS_FILE, "rb") as sas:
            proc = subprocess.Popen(
                [str(self.search_binary), *search_options, "--internal-plan-file", PLAN_FILE],
                stdin=sas, stdout=out, stderr=err,
                preexec_fn=self.call._get_preexec_function(time_limit, memory),
            )  # fmt: skip
            code = proc.wait()
        return {"exit_code": code, "component": "search"}

    def search_options(self, request: dict) -> list[str] | dict:
        """The search component's options, as the driver's argument parser sets them."""
        alias = request.get("alias")
        if not alias:
            return ["--search", request["search"]]
        if alias in self.aliases.ALIASES:
            return [x.replace(" ", "").replace("\n", "") for x in self.aliases.ALIASES[alias]]
        if alias in self.aliases.PORTFOLIOS:
            return {"unsupported": f"alias {alias!r} is a portfolio"}
        Path(STDERR_FILE).write_text(f"unknown alias: {alias!r}\n")
        return {"exit_code": self.codes.DRIVER_INPUT_ERROR, "component": "driver"}

    def translate(self, request: dict, overall_time: int, memory: int, out: int, err: int) -> int:
        """The translator's `__main__` in a child under the limits; the driver's exit-code rule."""
        time_limit = self.limits.get_time_limit(None, overall_time)
        set_limits = self.call._get_preexec_function(time_limit, memory)
        pid = os.fork()
        if pid == 0:
            code = 0
            try:
                os.dup2(out, 1)
                os.dup2(err, 2)
                if set_limits is not None:
                    set_limits()
                sys.argv = ["translate", request["domain"], request["problem"], "--sas-file", SAS_FILE]
                runpy.run_module("fast_downward.translate", run_name="__main__", alter_sys=True)
            except SystemExit as exc:
                code = _exit_code(exc)
            except BaseException:
                traceback.print_exc()
                code = 1
            finally:
                with contextlib.suppress(Exception):
                    sys.stdout.flush()
                    sys.stderr.flush()
                os._exit(code)
        _, status = os.waitpid(pid, 0)
        code = os.waitstatus_to_exitcode(status)
        # run_components.run_translate: 1 is a crash without an exception of its own
        return self.codes.TRANSLATE_CRITICAL_ERROR if code == 1 else code


def _exit_code(exc: SystemExit) -> int:
    if exc.code is None:
        return 0
    if isinstance(exc.code, int):
        return exc.code
    print(exc.code, file=sys.stderr)
    return 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
