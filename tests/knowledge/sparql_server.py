"""`amrorch sparql serve` as a real process on a free loopback port, for the endpoint tests."""

from __future__ import annotations

import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from contextlib import contextmanager

from orchestrator.knowledge.bootstrap import ensure_world_loaded
from orchestrator.store import open_store
from tests.knowledge.histories import append_case_41


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def case_41_log(folder) -> str:
    """A SQLite log holding the lab world and one run of case study 4.1; its URL."""
    url = f"sqlite:///{folder / 'log.db'}"
    with open_store(url) as store:
        ensure_world_loaded(store)
        append_case_41(store)
    return url


def serve_command(url: str, port: int, *options: str) -> list[str]:
    return [
        sys.executable,
        "-c",
        "from orchestrator.cli import main; main()",
        "sparql",
        "serve",
        "--db",
        url,
        "--port",
        str(port),
        *options,
    ]


@contextmanager
def sparql_server(url: str, *options: str, token: str = ""):
    """Serve `url`'s projection; yields the endpoint's URL once it answers. Stops it afterwards."""
    port = free_port()
    server = subprocess.Popen(serve_command(url, port, *options), stderr=subprocess.PIPE, text=True)
    base = f"http://127.0.0.1:{port}/sparql"
    headers = {"Authorization": f"Bearer {token}"} if token else {}
    deadline = time.monotonic() + 90
    try:
        while True:
            try:
                request = urllib.request.Request(base + "?query=ASK%7B%7D", headers=headers)
                with urllib.request.urlopen(request, timeout=30) as response:
                    assert response.status == 200
                    break
            except (urllib.error.URLError, ConnectionError):
                if server.poll() is not None or time.monotonic() > deadline:
                    raise RuntimeError(
                        f"sparql serve did not start: {server.stderr.read() if server.stderr else ''}"
                    ) from None
                time.sleep(0.2)
        yield base
    finally:
        server.terminate()
        try:
            server.wait(30)
        except subprocess.TimeoutExpired:
            server.kill()
            server.wait()
