"""Benchmark: the HTTP API under hostile input — schemathesis, slow SPARQL queries, oversized bodies.

Each group runs a real `amrorch serve --workers 0` process on loopback over a fresh SQLite log.
- schemathesis: every check over the live /openapi.json (the configuration of
  tests/service/schemathesis.toml, 20 examples an operation, fixed seed): cases run and failures.
- slow SPARQL: 50 four-way cross products sent at once (2 running, 48 waiting), then /healthz
  timed 50 times; the peer is /healthz on the same daemon before the queries. Then SIGTERM:
  how long the daemon takes to exit with the queries still there.
- big bodies: a 10 MB and a 50 MB POST /goals, time to the answer and the daemon's peak memory
  (VmHWM) growth; the peer is an ordinary goal.
Prints one line per figure: `name: value unit`. `--only GROUP` runs one group.
"""

from __future__ import annotations

import argparse
import os
import re
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parents[2]
AMRORCH = str(Path(sys.executable).parent / "amrorch")
SCHEMATHESIS = str(Path(sys.executable).parent / "schemathesis")
CONFIG = ROOT / "tests" / "service" / "schemathesis.toml"
GOAL = {
    "robot": "idmind",
    "orders": [{"order_id": "o1", "component_type": "box", "component": "box_1", "destination": "workstation_1"}],
}
SLOW = "SELECT (COUNT(*) AS ?n) WHERE { ?a ?b ?c . ?d ?e ?f . ?g ?h ?i . ?j ?k ?l }"
QUERIES = 50


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


class Served:
    """`amrorch serve --workers 0` in a temporary directory."""

    def __init__(self, folder: Path, **env: str) -> None:
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        environ = dict(os.environ, AMRORCH_LOG_LEVEL="warning", **env)
        self.process = subprocess.Popen(
            [AMRORCH, "serve", "--db", f"sqlite:///{folder / 'log.db'}", "--workers", "0", "--port", str(self.port)],
            env=environ,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        deadline = time.monotonic() + 120
        while True:
            try:
                if httpx.get(f"{self.url}/sparql", params={"query": "ASK {}"}, timeout=60).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            if time.monotonic() > deadline or self.process.poll() is not None:
                raise RuntimeError("amrorch serve did not start")
            time.sleep(0.2)

    def peak_memory_kib(self) -> int:
        status = Path(f"/proc/{self.process.pid}/status").read_text()
        return int(re.search(r"VmHWM:\s+(\d+) kB", status).group(1))

    def stop(self) -> float:
        """SIGTERM; seconds until the process exited."""
        started = time.monotonic()
        self.process.send_signal(signal.SIGTERM)
        try:
            self.process.wait(180)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()
        return time.monotonic() - started


def bench_schemathesis(folder: Path) -> None:
    served = Served(folder)
    try:
        result = subprocess.run(
            [
                SCHEMATHESIS,
                "--config-file",
                str(CONFIG),
                "run",
                f"{served.url}/openapi.json",
                "--checks",
                "all",
                "--max-examples",
                "20",
                "--seed",
                "20261216",
                "--workers",
                "1",
                "--request-timeout",
                "30",
            ],
            capture_output=True,
            text=True,
            cwd=folder,
            timeout=1800,
        )
    finally:
        served.stop()
    output = result.stdout + result.stderr
    cases = re.search(r"(\d+) generated", output)
    failures = re.search(r"(\d+) unique failures?", output)
    errors = re.search(r"(\d+) errored", output)
    print(f"schemathesis_cases: {cases.group(1) if cases else 0} cases")
    print(f"schemathesis_failures: {failures.group(1) if failures else 0} failures (exit {result.returncode})")
    print(f"schemathesis_errors: {errors.group(1) if errors else 0} errors")


def _healthz_ms(url: str, count: int = 50) -> list[float]:
    times = []
    with httpx.Client(base_url=url, timeout=60) as client:
        for _ in range(count):
            started = time.perf_counter()
            assert client.get("/healthz").status_code == 200
            times.append((time.perf_counter() - started) * 1e3)
    return times


def bench_slow_sparql(folder: Path) -> None:
    served = Served(
        folder, AMRORCH_SPARQL_TIMEOUT="120", AMRORCH_SPARQL_CONCURRENCY="2", AMRORCH_SPARQL_QUEUE=str(QUERIES - 2)
    )
    idle = _healthz_ms(served.url)
    statuses: list[int] = []

    def ask() -> None:
        try:
            statuses.append(httpx.get(f"{served.url}/sparql", params={"query": SLOW}, timeout=300).status_code)
        except httpx.HTTPError:
            statuses.append(0)

    askers = [threading.Thread(target=ask, daemon=True) for _ in range(QUERIES)]
    for asker in askers:
        asker.start()
    time.sleep(3.0)  # every query sent and waiting (none can finish: each runs for minutes)
    busy = _healthz_ms(served.url)
    full = httpx.get(f"{served.url}/sparql", params={"query": "ASK {}"}, timeout=60)
    stopped = served.stop()
    for asker in askers:
        asker.join(60)
    print(
        f"healthz_with_{QUERIES}_slow_queries: median {statistics.median(busy):.1f} ms, max {max(busy):.1f} ms "
        f"(idle peer: median {statistics.median(idle):.1f} ms, max {max(idle):.1f} ms)"
    )
    print(f"sparql_when_full: {full.status_code} Retry-After {full.headers.get('retry-after')} s")
    print(f"sigterm_exit_with_{QUERIES}_slow_queries: {stopped:.2f} s (answers: {sorted(set(statuses))})")


def bench_big_bodies(folder: Path) -> None:
    served = Served(folder)
    try:
        with httpx.Client(base_url=served.url, timeout=120) as client:
            base = served.peak_memory_kib()
            started = time.perf_counter()
            ok = client.post("/goals", json=GOAL)
            ordinary = (time.perf_counter() - started) * 1e3
            print(f"goal_ordinary: {ordinary:.1f} ms, status {ok.status_code} (peer)")
            for size_mb in (10, 50):
                body = b'{"robot": "' + b"r" * (size_mb << 20) + b'", "orders": []}'
                before = served.peak_memory_kib()
                started = time.perf_counter()
                try:
                    response = client.post("/goals", content=body, headers={"content-type": "application/json"})
                    status, length = str(response.status_code), len(response.content)
                except httpx.HTTPError as exc:  # the server may close before the upload ends
                    status, length = type(exc).__name__, 0
                took = (time.perf_counter() - started) * 1e3
                grew = (served.peak_memory_kib() - before) / 1024
                healthz = statistics.median(_healthz_ms(served.url, 10))
                print(
                    f"goal_{size_mb}mb: {took:.1f} ms to {status} ({length} B answer), peak memory +{grew:.1f} MiB "
                    f"(daemon peak {served.peak_memory_kib() / 1024:.0f} MiB, {base / 1024:.0f} at start), "
                    f"healthz after {healthz:.1f} ms"
                )
    finally:
        served.stop()


GROUPS = {"schemathesis": bench_schemathesis, "slow-sparql": bench_slow_sparql, "big-bodies": bench_big_bodies}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", choices=sorted(GROUPS))
    parser.add_argument("--quick", action="store_true", help="the slow-SPARQL group only, 8 queries")
    args = parser.parse_args()
    if args.quick:
        global QUERIES
        QUERIES, args.only = 8, args.only or "slow-sparql"
    for name, bench in GROUPS.items():
        if args.only in (None, name):
            with tempfile.TemporaryDirectory() as folder:
                bench(Path(folder))


if __name__ == "__main__":
    main()
