"""VDA 5050 over MQTT: state ingest, order latency and takeover, against `amrorch sim agv` on a real mosquitto.

Figures, one line each (`name: value unit`):
- vda.ingest.*: 50 simulated vehicles (a generated warehouse) publishing `state` every
  second and on every change; the bridge (master control, `VdaBridge`) steps at 10 Hz in
  this process: states ingested per second, the largest backlog left after a step, and
  this process's CPU share. Then the same vehicles at 20 states a second each, to find
  the bridge's ceiling.
- vda.order_latency.*: one vehicle (lab); a command recorded (ActionStarted committed) ->
  its order seen on the broker by a listening client -> the first state acknowledging it
  (ActionAccepted written); median and p99 over alternating undock/dock commands.
- vda.takeover.*: `amrorch worker` driving a mission is killed -9 mid-drive; a standby
  worker (already running) takes the world and the mission over: kill -> WorldStarted
  (restored_from) and kill -> the next order on the broker.
Needs /usr/sbin/mosquitto. Usage: python ops/bench/vda.py [--quick]
"""

from __future__ import annotations

import os
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from figures import figure

from orchestrator.adapters.vda5050.bridge import VdaBridge
from orchestrator.adapters.vda5050.fleet import vda_fleet
from orchestrator.adapters.vda5050.mqtt import BrokerUrl, Link
from orchestrator.adapters.vda5050.wire import Vehicle
from orchestrator.events import ActionAccepted, ActionEnded, ActionStarted, WorkerStarted, WorldStarted
from orchestrator.log import configure_logging
from orchestrator.runtime.appends import commit
from orchestrator.service.config import PolicyConfig
from orchestrator.service.goals import GoalIn, accept_goal
from orchestrator.store import NewEvent, open_store
from orchestrator.vocabulary import mission_stream

QUICK = "--quick" in sys.argv
AMRORCH = str(Path(sys.executable).with_name("amrorch"))
ROOT = Path(__file__).resolve().parents[2]
TMP = Path(tempfile.mkdtemp(prefix="vda-bench-"))


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _mosquitto() -> tuple[subprocess.Popen, str]:
    port = _port()
    conf = TMP / f"mosquitto-{port}.conf"
    conf.write_text(f"listener {port} 127.0.0.1\nallow_anonymous true\npersistence false\nmax_queued_messages 100000\n")
    process = subprocess.Popen(["/usr/sbin/mosquitto", "-c", str(conf)], stderr=subprocess.DEVNULL)
    for _ in range(200):
        try:
            socket.create_connection(("127.0.0.1", port), 0.2).close()
            return process, f"mqtt://127.0.0.1:{port}"
        except OSError:
            time.sleep(0.05)
    raise SystemExit("mosquitto did not start")


def _start(*args: str) -> subprocess.Popen:
    log = (TMP / "processes.log").open("ab")
    return subprocess.Popen([AMRORCH, *args], stdout=log, stderr=subprocess.STDOUT, start_new_session=True)


def _kill(process: subprocess.Popen | None) -> None:
    if process is not None and process.poll() is None:
        os.killpg(process.pid, signal.SIGKILL)
    if process is not None:
        process.wait()


def _online(world: VdaBridge, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while any(r.state is None for r in world.robots.values()):
        if time.monotonic() > deadline:
            raise SystemExit(f"vehicles sent no state: {[n for n, r in world.robots.items() if r.state is None]}")
        world.step_to(world.now)
        time.sleep(0.05)


# -- ingest ---------------------------------------------------------------------------------------


def ingest(broker: str, robots: int, state_every: float, seconds: float) -> tuple[float, float, int, float]:
    """(states ingested per second, states offered per second as a second client saw them, largest backlog
    after a step, CPU share of this process: the bridge and the counting client)."""
    out = TMP / f"warehouse-{robots}"
    subprocess.run(
        [sys.executable, str(ROOT / "ops/tools/make_warehouse.py"), "--robots", str(robots), "--boxes", "2", "--out", str(out)],
        check=True, stdout=subprocess.DEVNULL,
    )  # fmt: skip
    scenario = str(out / "scenario.yaml")
    agv = _start("sim", "agv", "--scenario", scenario, "--broker", broker, "--state-every", str(state_every))
    store = open_store(f"sqlite:///{TMP / f'ingest-{robots}-{state_every}.db'}")
    from sim.scenario import load_scenario

    spec = load_scenario(scenario)
    names = ", ".join(f"{r.name}=amrorch/{r.name}" for r in spec.robots)
    try:
        world = VdaBridge.start(store, vda_fleet(f"vda5050:{broker}", scenario, names), pace=1.0)
        _online(world)
        counter = Link(BrokerUrl.parse(broker), "bench-counter", ["uagv/v2/+/+/state"])  # what was offered
        backlog = 0
        counter.drain()
        received0, wall0, cpu0 = world.received, time.monotonic(), time.process_time()
        steps = 0
        while time.monotonic() - wall0 < seconds:
            steps += 1
            world.step_to(world.now + 0.1)
            backlog = max(backlog, world.link.inbox.qsize())
            time.sleep(max(0.0, wall0 + 0.1 * steps - time.monotonic()))  # 10 Hz, as the daemon's tick
        wall = time.monotonic() - wall0
        cpu = (time.process_time() - cpu0) / wall
        offered = len(counter.drain()) / wall  # what was on the broker up to now ...
        world.step_to(world.now + 0.1)  # ... which the bridge has all taken in after one more step
        rate = (world.received - received0) / wall
        counter.close()
        world.close()
        return rate, offered, backlog, cpu
    finally:
        _kill(agv)
        store.close()


# -- order latency ----------------------------------------------------------------------------------


def order_latency(broker: str, commands: int) -> tuple[list[float], list[float]]:
    """(recorded -> on the broker, recorded -> acknowledged) in milliseconds, one per command."""
    agv = _start("sim", "agv", "--scenario", "lab", "--broker", broker, "--pace", "20", "--state-every", "1")
    store = open_store(f"sqlite:///{TMP / 'latency.db'}")
    listener = Link(BrokerUrl.parse(broker), "bench-listener", [Vehicle("amrorch", "idmind").topic("order")])
    to_broker: list[float] = []
    to_ack: list[float] = []
    try:
        world = VdaBridge.start(store, vda_fleet(f"vda5050:{broker}", "lab", "idmind=amrorch/idmind"), pace=20.0)
        _online(world)
        for n in range(commands):
            action = "undock" if n % 2 == 0 else "dock"
            action_id = f"bench/a{n}"
            listener.drain()
            recorded = time.perf_counter()
            event = ActionStarted("bench", "idmind", action, ("idmind",), action_id)
            commit(store, {mission_stream("bench"): [NewEvent(event, sim_time=world.now)]})
            seen = acked = None
            deadline = time.monotonic() + 30
            while acked is None or not _ended(store, action_id):
                if time.monotonic() > deadline:
                    raise SystemExit(f"command {action_id} not acknowledged")
                world.step_to(world.now + 0.02)
                if seen is None and listener.drain():
                    seen = time.perf_counter()
                if (
                    acked is None
                    and world.robots["idmind"].command is not None
                    and world.robots["idmind"].command.accepted
                ):
                    acked = time.perf_counter()
                elif acked is None and world.robots["idmind"].command is None:
                    acked = time.perf_counter()  # accepted and ended within one step
                time.sleep(0.002)
            if seen is not None:
                to_broker.append(1000 * (seen - recorded))
            to_ack.append(1000 * (acked - recorded))
        world.close()
    finally:
        listener.close()
        _kill(agv)
        store.close()
    return to_broker, to_ack


def _ended(store, action_id: str) -> bool:
    return any(isinstance(r.event, ActionEnded) and r.event.action_id == action_id for r in store.read_all(1))


# -- takeover -------------------------------------------------------------------------------------------


def takeover(broker: str) -> tuple[float, float]:
    """(kill -> world taken over, kill -> the next order on the broker) in seconds, with a standby worker."""
    db = f"sqlite:///{tempfile.mkdtemp(dir=TMP)}/takeover.db"
    config = TMP / "takeover.toml"
    config.write_text(
        f'[database]\nurl = "{db}"\n'
        f'[fleet]\nsource = "vda5050:{broker}"\nmap = "lab"\nrobots = "idmind=amrorch/idmind"\npace = 5.0\n'
        '[workers]\nlease_ttl = 1.0\nheartbeat = 0.2\n[log]\nformat = "console"\nlevel = "warning"\n'
    )
    agv = _start("sim", "agv", "--scenario", "lab", "--broker", broker, "--pace", "5", "--state-every", "0.2")
    first = _start("worker", "--config", str(config), "--id", "w1")
    store = open_store(db)
    standby = None
    listener = Link(BrokerUrl.parse(broker), "bench-takeover", [Vehicle("amrorch", "idmind").topic("order")])
    try:
        _wait(lambda: any(isinstance(r.event, WorldStarted) for r in store.read_all(1)), 60)
        standby = _start("worker", "--config", str(config), "--id", "w2")
        _wait(
            lambda: any(isinstance(r.event, WorkerStarted) and r.event.worker_id == "w2" for r in store.read_all(1)), 60
        )
        time.sleep(1.0)  # the standby is up and polling for leases
        goal = {"mission_id": "m1", "robot": "idmind",
                "orders": [{"order_id": "o1", "component_type": "box", "component": "box_1", "destination": "workstation_1"}]}  # fmt: skip
        accept_goal(store, GoalIn.model_validate(goal), PolicyConfig().event())

        def undocking() -> bool:  # kill as the first command is taken up: the next order needs the new owner
            return any(isinstance(r.event, ActionAccepted) for r in store.read_all(1))

        _wait(undocking, 90)
        killed_at = store.last_position()
        listener.drain()
        os.killpg(first.pid, signal.SIGKILL)
        killed = time.monotonic()
        first.wait()
        _wait(lambda: any(isinstance(r.event, WorldStarted) for r in store.read_all(killed_at + 1)), 60)
        taken = time.monotonic() - killed
        _wait(lambda: bool(listener.drain()), 120)
        flowing = time.monotonic() - killed
        return taken, flowing
    finally:
        listener.close()
        for p in (agv, first, standby):
            _kill(p)
        store.close()


def _wait(predicate, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise SystemExit("timed out")
        time.sleep(0.02)


def main() -> None:
    configure_logging("warning", "console")
    broker_process, broker = _mosquitto()
    only = [a for a in sys.argv[1:] if not a.startswith("-")]
    try:
        if only == ["takeover"]:
            for _ in range(3):
                taken, flowing = takeover(broker)
                figure("vda.takeover.world_taken", taken, "s")
                figure("vda.takeover.orders_flowing", flowing, "s", at_most=2.0)
            return
        seconds = 10.0 if QUICK else 30.0
        rate, offered, backlog, cpu = ingest(broker, 50, 1.0, seconds)
        figure(
            "vda.ingest.states_per_s_50_vehicles_1hz", rate, "states/s",
            note=f"offered {offered:.1f}/s; largest backlog {backlog}; this process {100 * cpu:.0f}% of a core",
            at_least=0.99 * offered, compare=rate, target_unit="states/s = 99% of offered",
        )  # fmt: skip
        figure("vda.ingest.backlog_50_vehicles_1hz", backlog, "messages", at_most=50.0)
        rate, offered, backlog, cpu = ingest(broker, 50, 0.05, seconds)
        figure(
            "vda.ingest.states_per_s_50_vehicles_20hz", rate, "states/s",
            note=f"asked 1000/s, the vehicles' process offered {offered:.0f}/s; largest backlog {backlog}; "
            f"this process {100 * cpu:.0f}% of a core",
        )  # fmt: skip
        to_broker, to_ack = order_latency(broker, 10 if QUICK else 40)
        q = lambda xs, p: sorted(xs)[min(len(xs) - 1, int(p * len(xs)))]  # noqa: E731
        figure(
            "vda.order_latency.to_broker_median",
            statistics.median(to_broker),
            "ms",
            note=f"p99 {q(to_broker, 0.99):.1f} ms, n={len(to_broker)}",
        )
        figure(
            "vda.order_latency.to_ack_median",
            statistics.median(to_ack),
            "ms",
            note=f"p99 {q(to_ack, 0.99):.1f} ms; vehicle at pace 20, bridge stepped every 20 ms",
        )
        runs = [takeover(broker) for _ in range(2 if QUICK else 5)]
        taken, flowing = [t for t, _ in runs], [f for _, f in runs]
        figure(
            "vda.takeover.world_taken", statistics.median(taken), "s",
            note=f"median of {len(runs)}, max {max(taken):.2f} s; kill -9 -> WorldStarted by a standby worker; lease_ttl 1 s",
        )  # fmt: skip
        figure(
            "vda.takeover.orders_flowing", statistics.median(flowing), "s",
            note=f"median of {len(runs)}, max {max(flowing):.2f} s; kill -9 during an undock -> the next order on the broker",
            at_most=2.0,
        )  # fmt: skip
    finally:
        broker_process.terminate()
        broker_process.wait()


if __name__ == "__main__":
    main()
