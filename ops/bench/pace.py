"""Real time: the daemon at `--pace 1.0` with 20 robots on the warehouse, for `--minutes` of wall time.

A real daemon (`amrorch serve --fleet sim:warehouse --pace 1.0`, SQLite in a
temporary folder, one in-process worker) is given shuttle orders over HTTP (the
goals of ops/bench/fleet.py's shift, all at once: each robot does its own in turn),
so that every robot has work. The window opens once every robot's first mission has
started an action (start-up plans every mission at once; at most 5 minutes), and over
it the bench reads the world owner's clock from `live_state` (its sim time and the
wall time it was written).
Figures, one line each (`name: value unit`):
- pace error = |sim elapsed - wall elapsed| / wall elapsed (target < 1 %), and the
  largest drift between the two seen on the way;
- the daemon process's CPU over the window (user + system from /proc, every thread)
  as a share of one core (target < 25 %), and with its child processes (the planner);
- how busy the fleet was: robots moving (mean over samples), orders delivered.
Usage: python ops/bench/pace.py [--minutes 10] [--robots 20] [--quick]
"""

from __future__ import annotations

import argparse
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx

sys.path.insert(0, str(Path(__file__).resolve().parent))
from fleet import orders  # the shift's goals: one definition

from orchestrator.store import open_store
from orchestrator.store.live import LiveTable

AMRORCH = str(Path(sys.executable).parent / "amrorch")
WARMUP_MAX = 300.0  # wall seconds the window waits at most for every robot's first mission to start moving


def cpu_seconds(pid: int) -> float:
    """User + system CPU seconds of process `pid` so far (all its threads), from /proc/<pid>/stat."""
    text = Path(f"/proc/{pid}/stat").read_text()
    fields = text[text.rindex(")") + 2 :].split()  # after "pid (comm) "
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def tree_cpu_seconds(pid: int) -> float:
    """CPU seconds of `pid`, its reaped children and every live descendant (the resident planner, ...)."""
    text = Path(f"/proc/{pid}/stat").read_text()
    fields = text[text.rindex(")") + 2 :].split()
    total = sum(int(fields[k]) for k in (11, 12, 13, 14)) / os.sysconf("SC_CLK_TCK")
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            children = (task / "children").read_text().split()
        except OSError:
            continue
        for child in children:
            try:
                total += tree_cpu_seconds(int(child))
            except OSError:  # it exited meanwhile
                pass
    return total


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=10.0, help="wall minutes measured")
    parser.add_argument("--robots", type=int, default=20)
    parser.add_argument("--pace", type=float, default=1.0)
    parser.add_argument("--quick", action="store_true", help="1 minute")
    args = parser.parse_args()
    minutes = 1.0 if args.quick else args.minutes
    window = minutes * 60.0
    folder = Path(tempfile.mkdtemp(prefix="amrorch-bench-pace-"))
    db = f"sqlite:///{folder / 'pace.db'}"
    port = free_port()
    env = dict(
        os.environ,
        AMRORCH_LOG_LEVEL="warning",
        AMRORCH_SPARQL_PROJECTION=str(folder / "projection"),
        AMRORCH_FLEET_MAX_SIM_TIME="3600",
    )
    command = [AMRORCH, "serve", "--db", db, "--fleet", "sim:warehouse", "--pace", f"{args.pace:g}",
               "--port", str(port), "--workers", "1"]  # fmt: skip
    with open(folder / "daemon.log", "wb") as out:
        daemon = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL, stderr=out)
    url = f"http://127.0.0.1:{port}"
    try:
        for _ in range(1200):
            try:
                httpx.get(f"{url}/healthz", timeout=2).raise_for_status()
                break
            except httpx.HTTPError:
                if daemon.poll() is not None:
                    raise SystemExit(
                        f"the daemon exited ({daemon.returncode}): {(folder / 'daemon.log').read_text()}"
                    ) from None
                time.sleep(0.1)
        from sim.scenario import load_scenario

        names = [r.name for r in load_scenario("warehouse").robots][: args.robots]
        # Enough orders that no robot runs dry in the window (a shuttle takes a few minutes).
        goals = orders(len(names) * max(2, int(minutes / 1.5) + 2), max(1.0, minutes / 60.0), names, seed=1)
        with httpx.Client(base_url=url, timeout=30) as http:
            for _, goal in goals:
                http.post("/goals", json=goal.model_dump(mode="json", exclude_none=True)).raise_for_status()
        store = open_store(db, upgrade=False)
        live = LiveTable(store)
        while (value := live.get("world")) is None:
            time.sleep(0.1)
        # The window opens once every robot's first mission has planned and started (or after WARMUP_MAX):
        # the start-up's planning of every mission at once is not the steady state measured.
        began = time.perf_counter()
        while started_missions(store) < len(names) and time.perf_counter() - began < WARMUP_MAX:
            time.sleep(2.0)
        warmup = time.perf_counter() - began
        first = live.get("world")
        started_missions_at_open = started_missions(store)
        cpu0, tree0 = cpu_seconds(daemon.pid), tree_cpu_seconds(daemon.pid)
        ended0 = delivered(store)
        drift, moving = 0.0, []
        end = first.updated_at + window
        last = first
        while last.updated_at < end:
            time.sleep(min(5.0, max(0.05, end - last.updated_at)))
            value = live.get("world")
            if value is None or value.epoch != first.epoch:
                raise SystemExit("the world's owner changed during the window")
            last = value
            drift = max(drift, abs((last.sim_time - first.sim_time) - (last.updated_at - first.updated_at)))
            moving.append(sum(1 for r in last.payload["robots"].values() if abs(float(r.get("v") or 0.0)) > 1e-3))
            if daemon.poll() is not None:
                raise SystemExit(f"the daemon exited ({daemon.returncode})")
        cpu = cpu_seconds(daemon.pid) - cpu0
        tree = tree_cpu_seconds(daemon.pid) - tree0
        wall = last.updated_at - first.updated_at
        sim = last.sim_time - first.sim_time
        done = delivered(store) - ended0
        store.close()
    finally:
        daemon.send_signal(signal.SIGTERM)
        try:
            daemon.wait(60)
        except subprocess.TimeoutExpired:
            daemon.kill()
    error = abs(sim - wall) / wall
    share = cpu / wall
    print(
        f"pace_setup: {len(names)} robots, sim:warehouse, --pace {args.pace:g}, SQLite, {len(goals)} orders given; "
        f"window opened {warmup:.0f} s after the world started (every robot's first mission under way: "
        f"{started_missions_at_open} of {len(names)})"
    )
    print(
        f"pace_error: {100 * error:.3f} % over {wall:.0f} s wall ({sim:.1f} s sim; target < 1 %: "
        f"{'MET' if error < 0.01 else 'MISSED'})"
    )
    print(f"pace_max_drift: {drift:.2f} s (largest |sim - wall| since the window opened)")
    print(
        f"pace_daemon_cpu: {100 * share:.1f} % of one core ({cpu:.1f} s CPU over {wall:.0f} s; target < 25 %: "
        f"{'MET' if share < 0.25 else 'MISSED'})"
    )
    print(
        f"pace_daemon_cpu_with_children: {100 * tree / wall:.1f} % of one core ({tree:.1f} s CPU: the daemon and "
        "its child processes, the resident planner among them)"
    )
    mean_moving = sum(moving) / max(1, len(moving))
    print(f"pace_fleet_busy: {mean_moving:.1f} of {len(names)} robots moving on average, {done} orders delivered")


def started_missions(store) -> int:
    """Missions that have started an action (planned and dispatched)."""
    return len({r.stream_id for r in store.read_all(decode=False) if r.event_type == "ActionStarted"})


def delivered(store) -> int:
    return sum(1 for r in store.read_all(decode=False) if r.event_type == "MissionCompleted")


if __name__ == "__main__":
    main()
