"""Takeover of a paced fleet on PostgreSQL: kill -9 every worker (the world's owner among them), start new ones.

Real processes on a scratch database (made from AMRORCH_TEST_DATABASE_URL or
AMRORCH_BENCH_DATABASE_URL, dropped after): `--workers` `amrorch worker` processes run
the 10-robot lab fleet (`orchestrator.runtime.lab_fleet`) at `--pace` sim seconds per
wall second; each robot shuttles its own box between the workstations, its next goal
given before the last one ends, so every robot keeps moving. At each sim age of
`--ages` (default 10 min and 1 h) the bench starts as many new workers and waits
until each has recorded WorkerStarted (a cold `amrorch worker` start takes seconds
of imports, more on a loaded machine: it is reported on its own), notes the robots
that are moving (navigating, and their pose in the world owner's `live_state`
publication changed over the last ~0.5 s), kills every old worker (the world's owner among them) with
SIGKILL, and measures the wall time until every one of those robots moves again (its
pose advancing between two publications of the new owner), its move ends, or the new
world shows it waiting for traffic (`waiting_for`: a spot another robot holds, a robot in
its way; the world has taken it up and goes on with it as the old one would have).
Figures, one line each:
- takeover at each age: that wall time from the kill (target < 2 s; it must not grow
  with age), split into the wait for the dead owner's lease (its presence seen gone, or
  else its TTL) and what follows; and, on its own line, until the last of them moved,
  waits for traffic included;
- the same seen in the log: the first pose report of each robot under the new
  world's epoch (its `recorded_at`) minus the kill;
- snapshot restore cost: the new owner's take-up (`world.taken` in its log: restore
  the latest WorldSnapshot, re-simulate what followed it), and in this process the
  decode + `Fleet.restore` of that snapshot alone, with its size;
- the replacements' cold start, and leases they lost to late renewals.
Usage: python ops/bench/takeover.py [--pace 20] [--ages 600 3600] [--workers 3] [--robots 10] [--ttl 2] [--quick]
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
import uuid
from datetime import datetime
from pathlib import Path

import orjson
import sqlalchemy as sa

from orchestrator.events import PolicyConfigured
from orchestrator.log import configure_logging
from orchestrator.runtime.claims import PRESENCE_GRACE
from orchestrator.runtime.lab_fleet import fleet_names, load_fleet_world, write_fleet_scenario
from orchestrator.runtime.world_snapshot import takeover_point, unpack
from orchestrator.service.goals import GoalIn, accept_goal
from orchestrator.store import open_store
from orchestrator.store.live import LiveTable
from sim.fleet import Fleet
from sim.scenario import load_scenario
from sim.trace import TraceWriter

AMRORCH = str(Path(sys.executable).parent / "amrorch")
ROBOTS = 10
TTL = 2.0  # workers.lease_ttl (s, --ttl): the dead owner's world is free this long after its last renewal
# at the latest; on PostgreSQL its presence (`store/presence.py`) frees it sooner
HEARTBEAT = 0.5  # workers.heartbeat (s, --heartbeat)
POLL = 0.02  # wall seconds between the bench's reads of live_state
MOVED = 1e-4  # m: a pose that changed by more than this moved


def scratch_database() -> tuple[str, sa.Engine, str]:
    base = os.environ.get("AMRORCH_BENCH_DATABASE_URL") or os.environ.get("AMRORCH_TEST_DATABASE_URL")
    if not base:
        raise SystemExit("set AMRORCH_TEST_DATABASE_URL (postgresql+psycopg://...): the takeover runs on PostgreSQL")
    admin = sa.make_url(base)
    if not admin.drivername.startswith("postgresql"):
        raise SystemExit(f"AMRORCH_TEST_DATABASE_URL {admin.drivername}: the takeover bench needs PostgreSQL")
    name = f"amrorch_bench_{uuid.uuid4().hex[:8]}"
    engine = sa.create_engine(admin, isolation_level="AUTOCOMMIT")
    with engine.connect() as conn:
        conn.execute(sa.text(f'CREATE DATABASE "{name}"'))
    return admin.set(database=name).render_as_string(hide_password=False), engine, name


class Orders:
    """Robot k shuttles box_ws2_k between workstation_1 and workstation_2; `top_up` keeps two goals queued."""

    def __init__(self, store, robots: list[str]) -> None:
        self.store, self.robots = store, robots
        self.trips = dict.fromkeys(robots, 0)
        self.open = {r: set() for r in robots}
        self.ended = {"MissionCompleted": 0, "MissionAborted": 0}
        self.reasons: list[str] = []
        self.position = 1
        self.policy = PolicyConfigured()

    def give(self, robot: str) -> None:
        k = self.robots.index(robot) + 1
        self.trips[robot] += 1
        mission = f"{robot}-{self.trips[robot]:03d}"
        order = {
            "order_id": "o1",
            "component_type": "box",
            "component": f"box_ws2_{k:02d}",
            "destination": ("workstation_1", "workstation_2")[(self.trips[robot] - 1) % 2],
        }
        accept_goal(self.store, GoalIn.model_validate({"robot": robot, "mission_id": mission, "orders": [order]}),
                    self.policy)  # fmt: skip
        self.open[robot].add(mission)

    def top_up(self) -> None:
        for r in self.store.read_all(self.position, decode=False):
            self.position = r.position + 1
            if r.event_type in self.ended and r.stream_id.startswith("mission-"):
                self.ended[r.event_type] += 1
                mission = r.stream_id.removeprefix("mission-")
                if r.event_type == "MissionAborted":
                    self.reasons.append(f"{mission}: {r.payload.get('reason')}")
                for missions in self.open.values():
                    missions.discard(mission)
        for robot in self.robots:
            while len(self.open[robot]) < 2:
                self.give(robot)


class Workers:
    """`amrorch worker` processes on the scratch database, their logs in `folder`."""

    def __init__(self, url: str, scenario: Path, pace: float, folder: Path) -> None:
        self.url, self.scenario, self.pace, self.folder = url, scenario, pace, folder
        self.processes: dict[str, subprocess.Popen] = {}
        self.generation = 0

    def start(self, count: int) -> list[str]:
        """Start `count` new workers (their names)."""
        self.generation += 1
        env = dict(
            os.environ,
            AMRORCH_WORKERS_LEASE_TTL=str(TTL),
            AMRORCH_WORKERS_HEARTBEAT=str(HEARTBEAT),
            AMRORCH_FLEET_SOURCE=f"sim:{self.scenario}",
            AMRORCH_FLEET_PACE=str(self.pace),
            AMRORCH_FLEET_MAX_SIM_TIME="1800",
            AMRORCH_WORKERS_CAPACITY=str(-(-ROBOTS // count) + 1),  # the missions spread over the workers
            AMRORCH_LOG_FORMAT="json",
            AMRORCH_LOG_LEVEL="info",
        )
        names = [f"g{self.generation}w{i}" for i in range(1, count + 1)]
        for name in names:
            with open(self.folder / f"{name}.log", "wb") as out:
                self.processes[name] = subprocess.Popen(
                    [AMRORCH, "worker", "--db", self.url, "--id", name],
                    env=env, stdout=subprocess.DEVNULL, stderr=out,
                )  # fmt: skip
        return names

    def kill(self, names: list[str]) -> None:
        for name in names:
            self.processes[name].send_signal(signal.SIGKILL)
        for name in names:
            self.processes[name].wait(30)

    def stop(self) -> None:
        for process in self.processes.values():
            if process.poll() is None:
                process.send_signal(signal.SIGTERM)
        for process in self.processes.values():
            try:
                process.wait(60)
            except subprocess.TimeoutExpired:
                process.kill()

    def dead(self) -> list[str]:
        return [n for n, p in self.processes.items() if p.poll() not in (None, -signal.SIGKILL)]

    def logged(self, names: list[str], event: str) -> list[dict]:
        out = []
        for name in names:
            for line in (self.folder / f"{name}.log").read_text(errors="replace").splitlines():
                if f'"{event}"' in line:
                    try:
                        out.append(json.loads(line))
                    except json.JSONDecodeError:
                        pass
        return out


def poses(value) -> dict[str, tuple[float, float]]:
    return {name: (float(r["x"]), float(r["y"])) for name, r in value.payload["robots"].items()}


def actions(value) -> dict[str, str]:
    return {name: str(r.get("action") or "") for name, r in value.payload["robots"].items()}


def waiting(value) -> dict[str, str]:
    """Robots the world shows waiting for another robot or a person (traffic), with whom, by name."""
    out = {}
    for name, r in value.payload["robots"].items():
        w = r.get("waiting_for")
        if w:
            out[name] = f"{w['name']} to leave {w['spot']}" if w.get("spot") else f"{w['kind']} {w['name']} in the way"
    return out


def moved(a: tuple[float, float], b: tuple[float, float]) -> bool:
    return abs(a[0] - b[0]) > MOVED or abs(a[1] - b[1]) > MOVED


def moving_robots(live: LiveTable, window: float = 0.5) -> tuple[set[str], int, dict[str, str]]:
    """The robots navigating now whose published pose changed over `window` wall seconds, the publisher's
    epoch, and every robot's action. (A robot that arrived within the window and now waits for an
    operator is not moving: it would count as taken up only once the operator is done.)"""
    before = live.get("world")
    time.sleep(window)
    after = live.get("world")
    if before is None or after is None or after.epoch != before.epoch:
        return set(), -1, {}
    a, b = poses(before), poses(after)
    navigating = {n for n, r in after.payload["robots"].items() if r.get("mode")}
    return {n for n in b if n in a and n in navigating and moved(a[n], b[n])}, after.epoch, actions(after)


def run_to(live: LiveTable, orders: Orders, workers: Workers, age: float, pace: float) -> tuple[float, float]:
    """Wait until the world's sim time reaches `age`, topping up the orders; (wall s, achieved pace)."""
    started, sim0, last = time.perf_counter(), None, 0.0
    deadline = started + 600 + 10 * age / pace  # a loaded machine may not keep the pace
    while True:
        value = live.get("world")
        if value is not None:
            sim0 = value.sim_time if sim0 is None else sim0
            if value.sim_time >= age:
                wall = time.perf_counter() - started
                return wall, (value.sim_time - sim0) / max(wall, 1e-9)
        if time.perf_counter() - last > 1.0:
            orders.top_up()
            last = time.perf_counter()
            if workers.dead():
                raise SystemExit(f"workers died: {workers.dead()}; logs in {workers.folder}")
        if time.perf_counter() > deadline:
            raise SystemExit(f"sim age {age} s not reached in time (at {value.sim_time if value else None} s)")
        time.sleep(0.2)


def started_workers(store, names: list[str]) -> dict[str, float]:
    """worker -> recorded_at of its WorkerStarted, for those of `names` that have started."""
    return {
        r.payload["worker_id"]: r.recorded_at
        for r in store.read_stream("system", decode=False)
        if r.event_type == "WorkerStarted" and r.payload.get("worker_id") in names
    }


def takeover(store, live: LiveTable, orders: Orders, workers: Workers, old: list[str], count: int) -> dict:
    """Start `count` new workers and wait until they run; kill `old` with SIGKILL; time until every robot
    moving at the kill moves again."""
    spawned = time.time()
    new = workers.start(count)
    deadline = time.perf_counter() + 600.0
    while len(ready := started_workers(store, new)) < count:
        if time.perf_counter() > deadline or workers.dead():
            raise SystemExit(f"the new workers did not start: {sorted(set(new) - set(ready))}; {workers.folder}")
        orders.top_up()
        time.sleep(0.2)
    cold_start = max(ready.values()) - spawned
    time.sleep(2 * HEARTBEAT)  # their first heartbeats are over: they are idle standbys of the world
    orders.top_up()
    moving, epoch, doing = moving_robots(live)
    waited = time.perf_counter()
    while not moving and time.perf_counter() - waited < 120.0:  # all loading, planning or stuck: wait a little
        orders.top_up()
        moving, epoch, doing = moving_robots(live)
    if not moving:
        return {"moving": set(), "new": new, "cold_start": cold_start}
    last_position = store.read_all(decode=False)[-1].position
    kill_wall = time.time()
    killed = time.perf_counter()
    workers.kill(old)
    world_at = None
    prev: dict[str, tuple[float, float]] | None = None
    back: dict[str, float] = {}
    ended: set[str] = set()  # robots whose move ended in the new world before a pose change was seen
    # Robots the new world holds for traffic (a spot another robot holds, a robot in the way) before they
    # move: the world goes on with them as the old one would have, so they count as taken up then.
    waited: dict[str, tuple[float, str]] = {}
    # What each moving robot did in the new world's publications until it was back: (s, action, mode).
    story: dict[str, list[tuple[float, str, str]]] = {name: [] for name in moving}
    deadline = killed + 300.0
    while set(back) != moving and time.perf_counter() < deadline:
        value = live.get("world")
        now = time.perf_counter()
        if value is not None and value.epoch > epoch:
            world_at = world_at or now
            p, a, w = poses(value), actions(value), waiting(value)
            for name in moving - set(back):
                seen = (a[name], str(value.payload["robots"][name].get("mode") or ""))
                if not story[name] or story[name][-1][1:] != seen:
                    story[name].append((now - killed, *seen))
            if prev is not None:
                for name in moving - set(back):
                    if moved(prev[name], p[name]):
                        back[name] = now - killed
                    elif a[name] != doing[name]:
                        back[name] = now - killed
                        ended.add(name)
                    elif name in w and name not in waited:
                        waited[name] = (now - killed, w[name])
            prev = p
        time.sleep(POLL)
    # The same in the log: each robot's first pose report under a newer world epoch (recorded_at, wall clock).
    logged: dict[str, float] = {}
    for r in store.read_all(last_position + 1, decode=False):
        if (
            r.event_type == "ObservationRecorded"
            and r.stream_id.startswith("robot-")
            and (r.metadata.get("epoch") or 0) > epoch
        ):
            robot = r.stream_id.removeprefix("robot-")
            if robot in moving and robot not in logged:
                logged[robot] = r.recorded_at - kill_wall
    taken = [e for e in workers.logged(new, "world.taken") if e.get("how") == "resumed"]
    take_up_began = None
    if taken:
        at = datetime.fromisoformat(taken[0]["timestamp"].replace("Z", "+00:00")).timestamp()
        take_up_began = at - float(taken[0]["seconds"]) - kill_wall
    resumed = workers.logged(new, "mission.resumed")
    return {
        "moving": moving,
        "back": back,
        "ended": ended,
        "waited": waited,
        "story": story,
        "doing": doing,
        "world_at": None if world_at is None else world_at - killed,
        "logged": logged,
        "cold_start": cold_start,
        "take_up_began": take_up_began,
        "world_taken": taken[0] if taken else None,
        "resumed": [float(e.get("seconds", 0.0)) for e in resumed],
        "lost": len(workers.logged(new, "lease.lost")),
        "new": new,
    }


def restore_cost(store, scenario: Path) -> tuple[float, int, float]:
    """(seconds to decode and restore the latest WorldSnapshot, its stored size in bytes, its sim time)."""
    point = takeover_point(store)
    if point is None or point.snapshot is None:
        return float("nan"), 0, float("nan")
    record = point.record
    spec = load_scenario(str(scenario))
    size = len(orjson.dumps(record.payload))
    began = time.perf_counter()
    state = unpack(point.snapshot.state, f"position {record.position}")
    Fleet.restore(spec, state["fleet"], trace=TraceWriter())
    return time.perf_counter() - began, size, record.sim_time or 0.0


def taken_up(f: dict) -> float:
    """Seconds from the kill until every robot moving at it moved again or the new world held it for traffic."""
    back, waited = f["back"], f["waited"]
    return max(min(back[n], waited[n][0]) if n in waited else back[n] for n in f["moving"])


def report(age: float, f: dict, target: float) -> None:
    tag = f"takeover_at_{age / 60:.0f}min"
    if not f["moving"]:
        print(f"{tag}: MISSED: no robot moved for 2 min before the kill (the fleet stood still): nothing to measure")
        return
    moving, back = f["moving"], f["back"]
    if set(back) != moving:
        print(f"{tag}: MISSED: {sorted(moving - set(back))} of {len(moving)} moving robots did not move within 300 s")
        return
    waited = f["waited"]
    moved_again = max(back.values())
    total = taken_up(f)
    taken = f["world_taken"] or {}
    print(
        f"{tag}: {total:.2f} s from kill -9 until all {len(moving)} moving robots moved again or, in the new "
        f"world, waited for traffic (target < {target:.0f} s: {'MET' if total < target else 'MISSED'}; "
        f"{len(f['ended'])} of them by their move ending in the new world, {len(waited)} waiting)"
    )
    print(
        f"{tag}_moved_again: {moved_again:.2f} s (until the last of them moved, waits for traffic included; "
        + ("; ".join(f"{n} waited for {why} from {t:.2f} s" for n, (t, why) in sorted(waited.items())) or "none waited")
        + ")"
    )
    slowest = max(moving, key=lambda n: back[n])
    steps = ", ".join(f"{t:.2f} s {a or 'no action'}/{m or '-'}" for t, a, m in f["story"][slowest])
    print(
        f"{tag}_slowest: {slowest} ({f['doing'][slowest] or 'no action'} at the kill) back at {back[slowest]:.2f} s; "
        f"in the new world (action/mode): {steps}"
    )
    began = f["take_up_began"]
    if began is not None:
        print(
            f"{tag}_lease_wait: {began:.2f} s (kill until a standby began taking the world: the dead owner's "
            f"presence seen gone at two looks {PRESENCE_GRACE:g} s apart, or its TTL {TTL:g} s; standbys' "
            f"heartbeat {HEARTBEAT:g} s)"
        )
        print(f"{tag}_after_lease: {total - began:.2f} s (take-up began until every moving robot moved)")
    print(
        f"{tag}_world_take_up: {float(taken.get('seconds', float('nan'))):.3f} s "
        f"(at sim {float(taken.get('sim_time', float('nan'))):.1f} s: restore the latest WorldSnapshot, "
        "re-simulate what followed it, WorldStarted)"
    )
    if f["logged"]:
        worst = max(f["logged"].values())
        print(f"{tag}_in_log: {worst:.2f} s (kill until the last moving robot's first pose report of the new world)")
    if f["resumed"]:
        print(
            f"{tag}_mission_folds: {len(f['resumed'])} missions folded, longest {max(f['resumed']):.3f} s, "
            f"total {sum(f['resumed']):.3f} s"
        )
    print(
        f"{tag}_cold_start: {f['cold_start']:.1f} s (spawn of {len(f['new'])} `amrorch worker` processes until the "
        f"last recorded WorkerStarted; why the replacements are started before the kill)"
    )
    print(f"{tag}_leases_lost: {f['lost']} (by the new workers, renewals late under load)")


def main() -> None:
    global TTL, HEARTBEAT, ROBOTS
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pace", type=float, default=20.0, help="sim seconds per wall second")
    parser.add_argument("--ages", type=float, nargs="+", default=[600.0, 3600.0], help="sim ages of the kills (s)")
    parser.add_argument("--workers", type=int, default=3)
    parser.add_argument("--robots", type=int, default=ROBOTS, help="robots of the lab fleet (1-11)")
    parser.add_argument("--ttl", type=float, default=TTL, help="workers.lease_ttl (s)")
    parser.add_argument("--heartbeat", type=float, default=HEARTBEAT, help="workers.heartbeat (s)")
    parser.add_argument("--quick", action="store_true", help="kills at 60 s and 180 s sim, pace 20")
    parser.add_argument("--keep", action="store_true", help="keep the workers' logs and the database (printed)")
    args = parser.parse_args()
    if args.quick:
        args.ages, args.pace = [60.0, 180.0], 20.0
    TTL, HEARTBEAT, ROBOTS = args.ttl, args.heartbeat, args.robots
    configure_logging("warning", "console")
    url, engine, name = scratch_database()
    folder = Path(tempfile.mkdtemp(prefix="amrorch-bench-takeover-"))
    workers = None
    try:
        store = open_store(url)
        robots = fleet_names(ROBOTS)
        load_fleet_world(store, robots)
        scenario = write_fleet_scenario(folder, robots)
        orders = Orders(store, robots)
        orders.top_up()
        live = LiveTable(store)
        workers = Workers(url, scenario, args.pace, folder)
        current = workers.start(args.workers)
        results = []
        print(
            f"takeover_setup: {ROBOTS} robots (lab fleet), {args.workers} workers, pace {args.pace:g}, PostgreSQL",
            flush=True,
        )
        for age in sorted(args.ages):
            wall, pace = run_to(live, orders, workers, age, args.pace)
            f = takeover(store, live, orders, workers, current, args.workers)
            current = f["new"]
            results.append((age, f, wall, pace))
            print(
                f"takeover_run_to_{age / 60:.0f}min: {wall:.0f} s wall, achieved pace {pace:.1f} (asked {args.pace:g})"
            )
            report(age, f, 2.0)
            sys.stdout.flush()
        orders.top_up()
        cost, size, at = restore_cost(store, scenario)
        workers.stop()
        totals = [taken_up(f) for _, f, _, _ in results if f["moving"] and set(f["back"]) == f["moving"]]
        if len(totals) == len(results) >= 2:
            grows = totals[-1] > 1.5 * totals[0] + 0.25
            print(f"takeover_growth_with_age: {totals[-1] / totals[0]:.2f} x ({'GROWS' if grows else 'flat'})")
        print(f"takeover_snapshot_restore: {cost * 1000:.0f} ms (decode + Fleet.restore of the snapshot at sim "
              f"{at:.0f} s, {size / 1000:.0f} kB stored)")  # fmt: skip
        print(
            f"takeover_orders: {orders.ended['MissionCompleted']} delivered, {orders.ended['MissionAborted']} aborted"
            + (f" (first: {orders.reasons[0]})" if orders.reasons else "")
        )
        why: dict[str, int] = {}
        for reason in orders.reasons:
            key = reason.split(": ", 1)[-1][:80]
            why[key] = why.get(key, 0) + 1
        for reason, n in sorted(why.items(), key=lambda kv: -kv[1])[:3]:
            print(f"# aborted {n}x: {reason}")
        store.close()
    finally:
        if workers is not None:
            workers.stop()
        if not args.keep:
            with engine.connect() as conn:
                conn.execute(sa.text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))
        engine.dispose()
        if args.keep:
            print(f"# worker logs in {folder}; the log in {url} (drop it when done)")


if __name__ == "__main__":
    main()
