"""Chaos: three `amrorch worker` processes and an API daemon on a PostgreSQL server of the test's own,
which is restarted twice (once with `-m immediate`) and has its backends terminated ten times at
seeded random moments while 30 missions run on a three-robot fleet.

Afterwards every mission completed (an outage is never a mission's failure, and robots meeting in
the lab neither: one robot to a spot, stepping aside), no stream ends twice,
every stream's versions run 1..n, the processes are still the ones started, `GET /missions` says
what the log says, and `replay --all --verify` re-derives every decision.
"""

from __future__ import annotations

import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx
import pytest
import sqlalchemy as sa

from orchestrator.events import PolicyConfigured
from orchestrator.replay import verify
from orchestrator.runtime.lab_fleet import fleet_names, load_fleet_world, write_fleet_scenario
from orchestrator.service.goals import GoalIn, accept_goal
from orchestrator.service.views import fold_mission
from orchestrator.store import open_store
from tests.service.conftest import mission_story, wait_for
from tests.service.test_shutdown import free_port

AMRORCH = str(Path(sys.executable).parent / "amrorch")
PG_BIN = (
    Path("/usr/lib/postgresql")
    / (os.listdir("/usr/lib/postgresql")[0] if Path("/usr/lib/postgresql").is_dir() else "none")
    / "bin"
)
MISSIONS = 30
END_TYPES = ("MissionCompleted", "MissionAborted")
ROBOTS = fleet_names(3)
SEED = 5050


class Cluster:
    """A PostgreSQL cluster in a temporary directory, run as the `postgres` user, trust auth on loopback."""

    def __init__(self, root: Path) -> None:
        self.data = root / "pgdata"
        self.sockets = root / "pgsock"
        self.port = free_port()
        for d in (self.data, self.sockets):
            d.mkdir(parents=True)
            shutil.chown(d, "postgres", "postgres")
        self._as_postgres(str(PG_BIN / "initdb"), "-D", str(self.data), "--auth=trust", "-U", "postgres", "-E", "UTF8")
        self.url = f"postgresql+psycopg://postgres@127.0.0.1:{self.port}/postgres"

    def _as_postgres(self, *args: str) -> None:
        subprocess.run(["runuser", "-u", "postgres", "--", *args], check=True, capture_output=True)

    def _ctl(self, *args: str) -> None:
        options = f"-p {self.port} -k {self.sockets} -c listen_addresses=127.0.0.1 -c max_connections=200"
        self._as_postgres(str(PG_BIN / "pg_ctl"), "-D", str(self.data), "-o", options, "-w", "-t", "60", *args)

    def start(self) -> None:
        self._ctl("-l", str(self.data.parent / "pg.log"), "start")

    def stop(self, mode: str) -> None:
        self._ctl("-m", mode, "stop")

    def terminate_backends(self) -> int:
        engine = sa.create_engine(self.url, isolation_level="AUTOCOMMIT")
        try:
            with engine.connect() as conn:
                return len(
                    conn.execute(
                        sa.text(
                            "SELECT pg_terminate_backend(pid) FROM pg_stat_activity "
                            "WHERE backend_type = 'client backend' AND pid <> pg_backend_pid()"
                        )
                    ).all()
                )
        finally:
            engine.dispose()


def _goal(i: int) -> GoalIn:
    return GoalIn.model_validate(
        {
            "robot": ROBOTS[i % len(ROBOTS)],
            "mission_id": f"c{i:02d}",
            "orders": [
                {"order_id": "o1", "component_type": "box", "destination": ("workstation_1", "workstation_3")[i % 2]}
            ],
        }
    )


def _env(scenario: Path) -> dict[str, str]:
    return dict(
        os.environ,
        AMRORCH_WORKERS_LEASE_TTL="4",
        AMRORCH_WORKERS_HEARTBEAT="1",
        AMRORCH_FLEET_SOURCE=f"sim:{scenario}",
        AMRORCH_FLEET_PACE="20",
        AMRORCH_LOG_FORMAT="json",
        AMRORCH_LOG_LEVEL="info",  # store.retry lines are counted
    )


def _ended(url: str) -> int | None:
    try:
        with open_store(url) as store:
            return sum(
                1
                for i in range(MISSIONS)
                if {"MissionCompleted", "MissionAborted"}
                & {r.event_type for r in store.read_stream(f"mission-c{i:02d}", decode=False)}
            )
    except Exception:  # the server is down this moment: ask again
        return None


@pytest.mark.slow
@pytest.mark.skipif(os.geteuid() != 0, reason="runs its own PostgreSQL server as the postgres user (CI is root)")
def test_missions_ride_out_restarts_and_dropped_connections(tmp_path):
    # Not under tmp_path: pytest's base directory is root's own (mode 700), the server runs as postgres.
    root = Path(tempfile.mkdtemp(prefix="amrorch-chaos-"))
    shutil.chown(root, "postgres", "postgres")
    cluster = Cluster(root)
    cluster.start()
    processes: dict[str, subprocess.Popen] = {}
    logs = tmp_path / "logs"
    logs.mkdir()
    try:
        with open_store(cluster.url) as store:
            load_fleet_world(store, ROBOTS)
            for i in range(MISSIONS):
                accept_goal(store, _goal(i), PolicyConfigured())
        scenario = write_fleet_scenario(tmp_path, ROBOTS)
        env = _env(scenario)
        for name in ("w1", "w2", "w3"):
            with open(logs / f"{name}.log", "wb") as out:
                processes[name] = subprocess.Popen(
                    [AMRORCH, "worker", "--db", cluster.url, "--id", name],
                    env=env,
                    stdout=subprocess.DEVNULL,
                    stderr=out,
                )
        port = free_port()
        with open(logs / "api.log", "wb") as out:
            processes["api"] = subprocess.Popen(
                [AMRORCH, "serve", "--db", cluster.url, "--port", str(port), "--workers", "0"],
                env=dict(env, AMRORCH_SPARQL_PROJECTION=str(tmp_path / "projection")),
                stdout=subprocess.DEVNULL,
                stderr=out,
            )
        rng = random.Random(SEED)
        faults = ["terminate"] * 10 + ["restart:fast", "restart:immediate"]
        rng.shuffle(faults)
        injected = []
        for fault in faults:
            time.sleep(rng.uniform(2.0, 6.0))
            if fault == "terminate":
                injected.append((fault, cluster.terminate_backends()))
            else:
                cluster.stop(fault.split(":")[1])
                time.sleep(rng.uniform(1.0, 4.0))
                cluster.start()
                injected.append((fault, 0))
            assert all(p.poll() is None for p in processes.values()), (injected, _tails(logs))
        wait_for(lambda: _ended(cluster.url) == MISSIONS, timeout=900, interval=1.0)
        assert all(p.poll() is None for p in processes.values()), _tails(logs)

        client = httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=30)
        with open_store(cluster.url) as store:
            records = store.read_all()
            by_stream: dict[str, list] = {}
            for r in records:
                by_stream.setdefault(r.stream_id, []).append(r)
            for stream_id, items in by_stream.items():
                assert [r.stream_version for r in items] == list(range(1, len(items) + 1)), stream_id
            ends = {
                s: [r.event_type for r in items if r.event_type in ("MissionCompleted", "MissionAborted")]
                for s, items in by_stream.items()
                if s.startswith("mission-")
            }
            odd = {
                s: [(r.event_type, r.payload.get("reason")) for r in by_stream[s] if r.event_type in END_TYPES]
                for s, kinds in ends.items()
                if kinds != ["MissionCompleted"]
            }
            # None aborted: on an outage's account never, and robots that meet in the lab wait for a spot or
            # step aside rather than stand in each other's way until their sim time limit.
            stories = "\n".join(mission_story(by_stream[s], records) for s in sorted(odd))
            assert not odd, (odd, stories, _tails(logs))
            expected = {
                s.removeprefix("mission-"): fold_mission(s.removeprefix("mission-"), items).state
                for s, items in by_stream.items()
                if s.startswith("mission-")
            }
            shown = wait_for(
                lambda: (m := {v["mission_id"]: v["state"] for v in client.get("/missions").json()}) == expected and m,
                timeout=60,
            )
            assert shown == expected
            reports = verify(store, records=records)
        assert len(reports) == MISSIONS and all(r.identical for r in reports), [r.describe() for r in reports]
        print(_figures(injected, records, logs))
    finally:
        for process in processes.values():
            if process.poll() is None:
                process.send_signal(signal.SIGTERM)
        codes = {name: process.wait(60) for name, process in processes.items()}
        cluster.stop("fast")
        shutil.rmtree(root, ignore_errors=True)
    assert all(code == 0 for code in codes.values()), (codes, _tails(logs))


def _tails(logs: Path) -> str:
    return "\n".join(f"== {f.name}\n{f.read_text()[-2000:]}" for f in sorted(logs.glob("*.log")))


def _figures(injected: list[tuple[str, int]], records: list, logs: Path) -> str:
    """One line for the note: faults, backends terminated, missions completed, retries, longest stall."""
    text = "".join(f.read_text() for f in logs.glob("*.log"))
    retries = text.count('"event": "store.retry"') + text.count('"event": "store.unavailable"')
    mission_times = sorted(r.recorded_at for r in records if r.stream_id.startswith("mission-"))
    stall = max((b - a for a, b in zip(mission_times, mission_times[1:], strict=False)), default=0.0)
    completed = sum(1 for r in records if r.event_type == "MissionCompleted")
    return (
        f"chaos: {len(injected)} faults ({sum(1 for f, _ in injected if f == 'terminate')} terminations killing "
        f"{sum(n for _, n in injected)} backends, 2 restarts), {completed}/{MISSIONS} missions completed, "
        f"{retries} store retries logged, longest gap between mission events {stall:.1f} s"
    )
