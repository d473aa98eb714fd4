"""The daemon: the HTTP API on uvicorn, the mission worker and the API's read model, stopped together.

SIGTERM or SIGINT sets one stop event: the worker finishes its current tick,
halts every running tree (recorded) and appends `WorkerStopped`; live event
streams end; uvicorn drains and returns; the process exits 0. On start, the
worker resumes the log: goals accepted and not yet started are driven, and
missions interrupted mid-run are aborted (see `worker.INTERRUPTED` for why).
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator

import uvicorn
from prometheus_client import CollectorRegistry

from orchestrator.errors import ConfigurationError, OrchestratorError
from orchestrator.knowledge.bootstrap import ensure_world_loaded
from orchestrator.knowledge.projection import projection_path
from orchestrator.knowledge.query_worker import QueryWorker
from orchestrator.knowledge.world import WorldModel
from orchestrator.log import get_logger
from orchestrator.service.app import ServiceState, create_app
from orchestrator.service.config import ServiceConfig
from orchestrator.service.goals import WorldCatalog
from orchestrator.service.metrics import TimedStore, append_histogram, follow_log, register_service_metrics
from orchestrator.service.views import MissionBoard
from orchestrator.service.worker import MissionWorker
from orchestrator.store import open_store

log = get_logger("service.server")


class _Server(uvicorn.Server):
    """uvicorn's server, with its exit signals also stopping the worker, and not re-raised on exit."""

    def __init__(self, config: uvicorn.Config, stop: threading.Event) -> None:
        super().__init__(config)
        self.stop = stop

    def handle_exit(self, sig: int, frame) -> None:  # noqa: ANN001
        self.stop.set()
        super().handle_exit(sig, frame)

    @contextlib.contextmanager
    def capture_signals(self) -> Iterator[None]:
        # uvicorn re-raises a captured SIGTERM after shutdown, which would end the process
        # with a signal status; a graceful stop of the daemon is an exit 0.
        if threading.current_thread() is not threading.main_thread():
            yield
            return
        handled = (signal.SIGINT, signal.SIGTERM)
        previous = {sig: signal.signal(sig, self.handle_exit) for sig in handled}
        try:
            yield
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)


class Daemon:
    """`amrorch serve`: build with a checked ServiceConfig, then `serve()` (blocks until stopped)."""

    def __init__(self, config: ServiceConfig) -> None:
        self.config = config.check()
        self.stop = threading.Event()
        self.registry = CollectorRegistry()
        self.store = TimedStore(open_store(config.database.url), append_histogram(self.registry))
        ensure_world_loaded(self.store)
        self.board = MissionBoard()
        scenario = config.fleet.scenario
        self._check_scenario(scenario)
        self.worker = None
        if config.workers.count:
            from sim.adapter import SimAdapter

            seed = config.fleet.seed
            simulations: dict[str, SimAdapter] = {}

            def simulation(robot: str) -> SimAdapter:
                # One simulation a robot, carried on from mission to mission, so the simulated
                # lab stays where the log's world model says it is (the box delivered stays delivered).
                if robot not in simulations:
                    simulations[robot] = SimAdapter.from_scenario(scenario, seed)
                return simulations[robot]

            self.worker = MissionWorker(self.store, simulation,
                                        sim_speed=config.fleet.sim_speed, max_sim_time=config.fleet.max_sim_time)
        register_service_metrics(self.registry, self.board, self.worker.stats if self.worker else None)
        try:
            where = projection_path(config.database.url, config.sparql.projection or None)
        except ConfigurationError:
            raise ConfigurationError(
                "sparql.projection: a database that is not a SQLite file needs a directory for the SPARQL "
                "projection (set sparql.projection or AMRORCH_SPARQL_PROJECTION)") from None
        self.sparql = QueryWorker(config.database.url, where, timeout=config.sparql.timeout)
        self.state = ServiceState(
            store=self.store, board=self.board, catalog=WorldCatalog(WorldModel.from_store(self.store)),
            policy=config.policy.event(), registry=self.registry, stop=self.stop, token=config.http.token,
            sparql=self.sparql, health={"worker": "none" if self.worker is None else "starting"})
        self.app = create_app(self.state)
        self.server = _Server(uvicorn.Config(self.app, host=config.http.host, port=config.http.port,
                                             log_config=None, access_log=False, lifespan="off",
                                             timeout_graceful_shutdown=10), self.stop)
        self._threads: list[threading.Thread] = []

    @staticmethod
    def _check_scenario(scenario: str) -> None:
        from sim.scenario import load_scenario

        try:
            load_scenario(scenario)
        except Exception as exc:  # noqa: BLE001 - any failure to load is a configuration problem
            raise ConfigurationError(f"fleet.source sim:{scenario}: {exc}") from None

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

    def serve(self) -> None:
        """Run until SIGTERM/SIGINT or `shutdown()`; then stop the worker and close everything.

        Raises OrchestratorError (the CLI exits 1) when it stopped because the worker failed.
        """
        follower = threading.Thread(target=follow_log, args=(self.store, self.board, self.stop),
                                    name="amrorch-board", daemon=True)
        follower.start()
        self._threads.append(follower)
        if self.worker is not None:
            worker = threading.Thread(target=self._run_worker, name="amrorch-worker")
            worker.start()
            self._threads.append(worker)
        log.info("daemon.serving", host=self.config.http.host, port=self.config.http.port,
                 db=self.store.url_for_display, workers=self.config.workers.count)
        try:
            self.server.run()
        finally:
            self.stop.set()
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
