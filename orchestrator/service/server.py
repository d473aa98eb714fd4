"""The daemon: the HTTP API on uvicorn, the fleet's workers and the API's read model, stopped together.

SIGTERM or SIGINT sets one stop event: the worker finishes its current step, gives
its leases back (the world and its missions go on from the log, here after a
restart or in another worker) and appends `WorkerStopped`; child workers get
SIGTERM and do the same; live event streams end; uvicorn drains and returns; the
process exits 0. On start, the worker takes up the log: the world where the log
left it (`runtime.world_host.WorldHost.resume`), accepted goals started, running
missions folded from the log and carried on (`runtime.fold`). A child worker that
dies is started again.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import itertools
import os
import signal
import socket
import subprocess
import sys
import threading
from collections.abc import Iterator
from pathlib import Path

import uvicorn
from prometheus_client import CollectorRegistry

from orchestrator.errors import ConfigurationError, OrchestratorError, StoreUnavailable
from orchestrator.knowledge.bootstrap import ensure_world_loaded
from orchestrator.knowledge.projection import projection_path
from orchestrator.knowledge.query_worker import QueryWorker
from orchestrator.knowledge.scenario_world import world_for_scenario
from orchestrator.log import get_logger
from orchestrator.runtime.claims import default_claims
from orchestrator.runtime.worker import FleetSource, FleetWorker
from orchestrator.runtime.world_host import LiveFleet, WorldSettings
from orchestrator.service.app import ServiceState, create_app
from orchestrator.service.config import ServiceConfig, config_environment
from orchestrator.service.fleet_views import FleetViews
from orchestrator.service.goals import WorldCatalog
from orchestrator.service.metrics import TimedStore, append_histogram, follow_log, register_service_metrics
from orchestrator.service.projector import ProjectorRole
from orchestrator.service.stop_signals import stop_on_signals
from orchestrator.service.views import MissionBoard
from orchestrator.store import EventStore, open_store, retry_unavailable

log = get_logger("service.server")


#: Wall seconds before a child worker that died is started again.
RESPAWN_DELAY = 1.0
#: prctl(2) option: the signal a process gets when its parent thread ends.
PR_SET_PDEATHSIG = 1
_DAEMONS = itertools.count(1)


def check_scenario(scenario: str) -> None:
    """Raise ConfigurationError naming `fleet.source` if its scenario does not load."""
    from sim.scenario import load_scenario

    try:
        load_scenario(scenario)
    except Exception as exc:
        raise ConfigurationError(f"fleet.source sim:{scenario}: {exc}") from None


def build_worker(
    store: EventStore, config: ServiceConfig, worker_id: str | None = None, live: LiveFleet | None = None
) -> FleetWorker:
    """A fleet worker of `config` on `store`: it takes the world when that is free, and leases missions."""
    return FleetWorker(
        store,
        FleetSource(config.fleet.scenario, config.fleet.seed),
        worker_id=worker_id,
        claims=default_claims(store, config.workers.lease_ttl),
        pace=config.fleet.pace,
        tick_period=config.policy.tick_period,
        heartbeat_every=config.workers.heartbeat,
        capacity=config.workers.capacity,
        settings=WorldSettings(config.world.pose_every, config.world.snapshot_every),
        live=live,
        world_factory=_world_factory(config, worker_id, live),
    )


def _world_factory(config: ServiceConfig, worker_id: str | None, live: LiveFleet | None):
    """The bridge to VDA 5050 vehicles for a `vda5050:` fleet; None: the simulator (the worker's default)."""
    if not config.fleet.is_vda5050:
        return None
    from orchestrator.adapters.vda5050.bridge import vda_world_factory
    from orchestrator.adapters.vda5050.fleet import vda_fleet

    fleet = vda_fleet(config.fleet.source, config.fleet.map, config.fleet.robots)
    settings = WorldSettings(config.world.pose_every, config.world.snapshot_every)
    return vda_world_factory(fleet, pace=config.fleet.pace, host=worker_id or "", settings=settings, live=live)


def run_worker(config: ServiceConfig, worker_id: str | None = None) -> None:
    """`amrorch worker`: one headless mission worker until SIGTERM/SIGINT (then halts, records, exits 0)."""
    config = config.check()
    check_scenario(config.fleet.scenario)
    stop = threading.Event()
    with stop_on_signals(stop):
        world = world_for_scenario(config.fleet.scenario)
        store = retry_unavailable(lambda: open_store(config.database.url), what="open the event store", stop=stop)
        try:
            retry_unavailable(lambda: ensure_world_loaded(store, world=world), what="load the world", stop=stop)
            build_worker(store, config, worker_id).run(stop)
        finally:
            store.close()


def die_with_parent(parent: int) -> None:
    """In a child before it runs: SIGTERM to it when the thread that started it ends, so a daemon killed
    with -9 leaves no worker behind (Linux PR_SET_PDEATHSIG; elsewhere nothing). A parent that died
    before the call cannot signal any more: the child then exits at once."""
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
        if os.getppid() != parent:
            os._exit(1)


class ChildWorkers:
    """The `workers.count - 1` `amrorch worker` processes of a daemon, started again when one dies."""

    def __init__(self, config: ServiceConfig, count: int) -> None:
        self.count = count
        self.command = [str(Path(sys.executable).parent / "amrorch"), "worker"]
        self.env = dict(os.environ, **config_environment(config))
        self.env.pop("AMRORCH_CONFIG", None)  # the variables carry the whole configuration
        self.processes: list[subprocess.Popen] = []
        self.restarts = 0

    def start(self) -> None:
        self.processes = [self._spawn() for _ in range(self.count)]

    def _spawn(self) -> subprocess.Popen:
        return subprocess.Popen(self.command, env=self.env, preexec_fn=functools.partial(die_with_parent, os.getpid()))

    def watch(self, stop: threading.Event) -> None:
        """Start again every child that exited while the daemon runs (a thread)."""
        while not stop.wait(RESPAWN_DELAY):
            for i, process in enumerate(self.processes):
                if process.poll() is not None and not stop.is_set():
                    log.warning("worker.child_exited", pid=process.pid, returncode=process.returncode)
                    self.processes[i] = self._spawn()
                    self.restarts += 1

    def stop(self, timeout: float = 30.0) -> None:
        """SIGTERM every child and wait for each (SIGKILL after `timeout`)."""
        for process in self.processes:
            if process.poll() is None:
                process.send_signal(signal.SIGTERM)
        for process in self.processes:
            try:
                process.wait(timeout)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()


class _Server(uvicorn.Server):
    """uvicorn's server, with its exit signals also stopping the worker, and not re-raised on exit."""

    def __init__(self, config: uvicorn.Config, stop: threading.Event) -> None:
        super().__init__(config)
        self.stop = stop

    @contextlib.contextmanager
    def capture_signals(self) -> Iterator[None]:
        # uvicorn re-raises a captured SIGTERM after shutdown, which would end the process
        # with a signal status; a graceful stop of the daemon is an exit 0. Its handle_exit only sets flags;
        # the daemon's stop is set from a thread (`stop_signals`).
        with stop_on_signals(self.stop, also=super().handle_exit):
            yield


class Daemon:
    """`amrorch serve`: build with a checked ServiceConfig, then `serve()` (blocks until stopped)."""

    def __init__(self, config: ServiceConfig) -> None:
        self.config = config.check()
        self.stop = threading.Event()
        self.registry = CollectorRegistry()
        # Start-up rides out an outage as the running daemon does (a connection lost here is no reason to exit).
        check_scenario(config.fleet.scenario)
        world = world_for_scenario(config.fleet.scenario)
        opened = retry_unavailable(lambda: open_store(config.database.url), what="open the event store")
        self.store = TimedStore(opened, append_histogram(self.registry))
        retry_unavailable(lambda: ensure_world_loaded(self.store, world=world), what="load the world")
        self.board = MissionBoard()
        self.live = LiveFleet()
        self.worker = None
        if config.workers.count:
            self.worker = build_worker(self.store, config, live=self.live)
        register_service_metrics(self.registry, self.board, self.worker.stats if self.worker else None)
        try:
            where = projection_path(config.database.url, config.sparql.projection or None)
        except ConfigurationError:
            raise ConfigurationError(
                "sparql.projection: a database that is not a SQLite file needs a directory for the SPARQL "
                "projection (set sparql.projection or AMRORCH_SPARQL_PROJECTION)"
            ) from None
        self.daemon_id = f"{socket.gethostname()}-{os.getpid()}-{next(_DAEMONS)}"
        self.sparql = ProjectorRole(
            self.store,
            QueryWorker(
                config.database.url,
                where,
                timeout=config.sparql.timeout,
                concurrency=config.sparql.concurrency,
                queue=config.sparql.queue,
            ),
            self.daemon_id,
            ttl=config.workers.lease_ttl,
            token=config.http.token,
            timeout=config.sparql.timeout,
            address=self.address,
        )
        self.state = ServiceState(
            store=self.store,
            board=self.board,
            catalog=retry_unavailable(lambda: WorldCatalog.following(self.store), what="read the world's catalogue"),
            policy=config.goal_policy(),
            registry=self.registry,
            stop=self.stop,
            token=config.http.token,
            sparql=self.sparql,
            health={"worker": "none" if self.worker is None else "starting"},
            fleet=FleetViews(self.store, self.live, self.board, config.fleet.scenario),
            cors_origins=config.http.origins,
            max_body_bytes=config.http.max_body_bytes,
        )
        self.app = create_app(self.state)
        self.server = _Server(
            uvicorn.Config(
                self.app,
                host=config.http.host,
                port=config.http.port,
                log_config=None,
                access_log=False,
                lifespan="off",
                timeout_graceful_shutdown=10,
            ),
            self.stop,
        )
        self._threads: list[threading.Thread] = []
        self.children = ChildWorkers(config, config.workers.count - 1) if config.workers.count > 1 else None

    @property
    def port(self) -> int | None:
        """The bound port once serving (useful with port 0)."""
        servers = getattr(self.server, "servers", None) or []
        for server in servers:
            for sock in server.sockets:
                return sock.getsockname()[1]
        return None

    def _run_worker(self) -> None:
        assert self.worker is not None
        self.state.health["worker"] = "running"
        try:
            self.worker.run(self.stop)
            self.state.health["worker"] = "stopped"
        except Exception:  # logged by the worker; the daemon stops rather than run without one
            self.state.health["worker"] = "failed"
            self.stop.set()
            self.server.should_exit = True

    def address(self) -> str | None:
        """This daemon's base URL for other daemons on its host, once it is bound."""
        port = self.port
        if port is None:
            return None
        host = self.config.http.host
        return f"http://{'127.0.0.1' if host in ('0.0.0.0', '::', '') else host}:{port}"

    def _hold_projector(self) -> None:
        """Once the server is bound, take or renew the projector role every heartbeat (see projector.py)."""
        while not self.server.started and not self.stop.wait(0.05):
            pass
        address = self.address()
        while not self.stop.is_set() and address is not None:
            try:
                self.sparql.maintain(address)
            except StoreUnavailable as exc:  # an outage: the role is taken up again once the log is back
                log.warning("projector.store_unavailable", error=str(exc))
            except OrchestratorError:
                log.exception("projector.maintain_failed")
            self.stop.wait(self.config.workers.heartbeat)

    def serve(self) -> None:
        """Run until SIGTERM/SIGINT or `shutdown()`; then stop the worker and close everything.

        Raises OrchestratorError (the CLI exits 1) when it stopped because the worker failed.
        """
        follower = threading.Thread(
            target=follow_log, args=(self.store, self.board, self.stop), name="amrorch-board", daemon=True
        )
        follower.start()
        self._threads.append(follower)
        if self.worker is not None:
            worker = threading.Thread(target=self._run_worker, name="amrorch-worker")
            worker.start()
            self._threads.append(worker)
        if self.children is not None:
            self.children.start()
            self._watcher = threading.Thread(
                target=self.children.watch, args=(self.stop,), name="amrorch-children", daemon=True
            )
            self._watcher.start()
        projector = threading.Thread(target=self._hold_projector, name="amrorch-projector", daemon=True)
        projector.start()
        self._threads.append(projector)
        log.info(
            "daemon.serving",
            host=self.config.http.host,
            port=self.config.http.port,
            db=self.store.url_for_display,
            workers=self.config.workers.count,
        )
        try:
            self.server.run()
        finally:
            self.stop.set()
            if self.children is not None:
                self._watcher.join(RESPAWN_DELAY + 5)  # no child is started again from here on
                self.children.stop()
            for thread in self._threads:
                thread.join(60)
            self.sparql.close()
            self.store.close()
            log.info("daemon.stopped", worker=self.state.health.get("worker"))
        if self.state.health.get("worker") == "failed":
            raise OrchestratorError("the mission worker failed (its error is in the log); the daemon stopped")

    def shutdown(self) -> None:
        """Ask a serving daemon to stop (from another thread), as SIGTERM does."""
        self.stop.set()
        self.server.should_exit = True
