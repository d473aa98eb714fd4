"""Benchmark: the operator console in headless Chromium (Debian's `chromium`, through Playwright).

Each group runs a real `amrorch serve` process on loopback over a fresh SQLite log.
- paint: a cold browser context opens `/` ten times; first contentful paint and the time until
  the inbox's content is on screen (first meaningful paint); the peer is a plain HTTP GET of
  the same data (/operator/requests) from Python.
- failure: the lab of case 4.1 at `--pace max`; a goal for six boxes fails (box_1 missing) and
  CallHelp raises a request (answered "partial 3" so the next run can start); the time from the FailureDetected event's `recorded_at` to the
  request's card appearing in an open inbox (a MutationObserver stamps it), five times; the peer
  is the same delay seen by polling GET /operator/requests every 10 ms.
- map: the warehouse (20 robots) at `--pace 1.0` (with `--goals`, a goal for every robot first),
  the map page open for `--seconds`: pose frames applied per second and the JS heap
  growth between the first and the last tenth of the run.
Prints one line per figure (ops/bench/figures.py). `--only GROUP` runs one group.
"""

from __future__ import annotations

import argparse
import os
import shutil
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx
from playwright.sync_api import sync_playwright

sys.path.insert(0, str(Path(__file__).resolve().parent))
from figures import figure

AMRORCH = str(Path(sys.executable).parent / "amrorch")
CHROMIUM = os.environ.get("AMRORCH_CHROMIUM") or shutil.which("chromium") or "chromium"
SIX = {"component_type": "box", "component": "box_1", "destination": "workstation_1", "quantity": 6,
       "priority": "HighPriority", "time_constraint": "TightSchedule"}  # fmt: skip


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


class Served:
    """`amrorch serve` on a free loopback port over a fresh log in `folder`."""

    def __init__(self, folder: Path, fleet: str, pace: str, workers: int = 1) -> None:
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        cmd = [AMRORCH, "serve", "--db", f"sqlite:///{folder / 'log.db'}", "--fleet", fleet, "--pace", pace,
               "--workers", str(workers), "--port", str(self.port)]  # fmt: skip
        environ = dict(os.environ, AMRORCH_LOG_LEVEL="warning")
        self.process = subprocess.Popen(cmd, env=environ, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + 180
        while True:
            try:
                world = httpx.get(f"{self.url}/world", timeout=30).json()
                if world.get("sim_time") is not None or (workers == 0 and "scenario" in world):
                    break
            except (httpx.HTTPError, ValueError):
                pass
            if time.monotonic() > deadline or self.process.poll() is not None:
                raise RuntimeError("amrorch serve did not start")
            time.sleep(0.2)

    def stop(self) -> None:
        self.process.terminate()
        try:
            self.process.wait(120)
        except subprocess.TimeoutExpired:
            self.process.kill()


def _browser(p):
    return p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox", "--enable-precise-memory-info"])


def bench_paint(folder: Path) -> None:
    served = Served(folder, "sim:lab", "max", workers=0)
    try:
        fcp, fmp = [], []
        with sync_playwright() as p:
            browser = _browser(p)
            for _ in range(10):
                context = browser.new_context(viewport={"width": 1280, "height": 800})
                page = context.new_page()
                page.goto(f"{served.url}/")
                page.wait_for_selector(".requests .empty, .requests .request")
                fmp.append(page.evaluate("performance.now()"))
                fcp.append(page.evaluate(
                    "performance.getEntriesByName('first-contentful-paint')[0]?.startTime ?? NaN"))  # fmt: skip
                context.close()
            browser.close()
        peer = []
        with httpx.Client(base_url=served.url) as client:
            for _ in range(10):
                started = time.perf_counter()
                client.get("/operator/requests").raise_for_status()
                peer.append((time.perf_counter() - started) * 1000)
        figure("console.first_contentful_paint", statistics.median(fcp), "ms", note="median of 10 cold loads")
        figure("console.first_meaningful_paint", statistics.median(fmp), "ms",
               note=f"inbox content on screen; peer: GET /operator/requests {statistics.median(peer):.1f} ms; "
               f"load average {os.getloadavg()[0]:.1f}",
               at_most=1000)  # fmt: skip
    finally:
        served.stop()


def bench_failure(folder: Path, runs: int = 5) -> None:
    served = Served(folder, "sim:case_4_1", "max")
    try:
        seen_ms, polled_ms = [], []
        with sync_playwright() as p, httpx.Client(base_url=served.url, timeout=60) as client:
            browser = _browser(p)
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            page.goto(f"{served.url}/#/inbox")
            page.wait_for_selector(".requests")
            page.evaluate("""() => { window.__seen = {};
              new MutationObserver(() => document.querySelectorAll('[data-request]').forEach((el) => {
                window.__seen[el.dataset.request] ??= Date.now(); })).observe(document.body, {subtree: true, childList: true}); }""")
            for i in range(runs):
                mission = f"bench-{i}"
                client.post("/goals", json={"robot": "idmind", "mission_id": mission,
                                            "orders": [dict(SIX, order_id="o1")]}).raise_for_status()  # fmt: skip
                request_id = f"{mission}-h1"
                deadline = time.monotonic() + 300
                polled = None
                while time.monotonic() < deadline:
                    if polled is None and any(
                        r["request_id"] == request_id for r in client.get("/operator/requests").json()
                    ):
                        polled = time.time() * 1000
                    if page.evaluate(f"window.__seen[{request_id!r}] ?? null") is not None and polled is not None:
                        break
                    time.sleep(0.01)
                events = client.get(f"/missions/{mission}/events").json()
                failed_at = next(e["recorded_at"] for e in events if e["event_type"] == "FailureDetected") * 1000
                seen_ms.append(page.evaluate(f"window.__seen[{request_id!r}]") - failed_at)
                polled_ms.append(polled - failed_at)
                # Partial 3 (any three boxes) completes the mission and leaves the robot in service.
                answer = {"action": "partial", "quantity": 3}
                client.post(f"/operator/requests/{request_id}", json=answer).raise_for_status()
                while client.get(f"/missions/{mission}").json()["state"] not in ("completed", "aborted"):
                    time.sleep(0.1)
            browser.close()
        figure("console.failure_to_request_on_screen", statistics.median(seen_ms), "ms",
               note=f"median of {len(seen_ms)}; peer: polling the API every 10 ms {statistics.median(polled_ms):.0f} ms",
               at_most=500)  # fmt: skip
    finally:
        served.stop()


def bench_map(folder: Path, seconds: float, goals: bool) -> None:
    served = Served(folder, "sim:warehouse", "1.0")
    try:
        accepted = 0
        with httpx.Client(base_url=served.url, timeout=60) as client:
            if not goals:
                catalog = {"robots": []}
            else:
                catalog = client.get("/world/catalog").json()
            for i, robot in enumerate(catalog["robots"]):
                workstations = [loc["name"] for loc in catalog["locations"] if loc["kind"] == "workstation"]
                kind = catalog["component_types"][0]
                order = {"order_id": "o1", "component_type": kind, "destination": workstations[i % len(workstations)]}
                accepted += client.post("/goals", json={"robot": robot, "orders": [order]}).status_code == 201
        with sync_playwright() as p:
            browser = _browser(p)
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            page.goto(f"{served.url}/#/map")
            page.wait_for_selector("[data-robot]")
            robots = page.locator("[data-robot]").count()
            t0 = page.evaluate("performance.now()")
            stamp0 = page.locator("#sim-time").inner_text()
            samples = []
            start = time.monotonic()
            changes, last = 0, None
            while time.monotonic() - start < seconds:
                text = page.locator("#sim-time").inner_text()
                if text != last:
                    changes, last = changes + 1, text
                samples.append(page.evaluate("performance.memory.usedJSHeapSize"))
                time.sleep(0.02)
            elapsed = (page.evaluate("performance.now()") - t0) / 1000
            sim_advanced = float(page.locator("#sim-time").inner_text()) - float(stamp0)
            browser.close()
        tenth = max(1, len(samples) // 10)
        growth = (statistics.mean(samples[-tenth:]) - statistics.mean(samples[:tenth])) / 1e6
        figure("console.map_update_rate", changes / elapsed, "Hz",
               note=f"{robots} robots on the map, {accepted} goals accepted, pace 1.0: the world went {sim_advanced:.1f} "
               f"sim s in {elapsed:.0f} s; load average {os.getloadavg()[0]:.1f}",
               at_least=5)  # fmt: skip
        figure("console.map_heap_growth", growth, "MB", note=f"JS heap, first vs last tenth of {elapsed:.0f} s")
    finally:
        served.stop()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", choices=["paint", "failure", "map"])
    parser.add_argument("--seconds", type=float, default=60.0, help="how long the map page is watched")
    parser.add_argument("--goals", action="store_true", help="give every warehouse robot a goal first")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        for name in ("paint", "failure", "map"):
            if args.only in (None, name):
                folder = Path(tmp) / name
                folder.mkdir()
                if name == "map":
                    bench_map(folder, args.seconds, args.goals)
                else:
                    {"paint": bench_paint, "failure": bench_failure}[name](folder)


if __name__ == "__main__":
    main()
