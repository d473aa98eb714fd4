"""MissionWorker without HTTP: one mission a robot at a time, decisions as alone, pacing, failure."""

from __future__ import annotations

import threading

from orchestrator.events import PolicyConfigured
from orchestrator.knowledge.world import WorldModel
from orchestrator.mission.runner import MissionRunner
from orchestrator.mission.simulation import SimulatedFleet, mission_seed, scenario_at
from orchestrator.mission.state import MissionOrder
from orchestrator.service.goals import GoalIn, accept_goal
from orchestrator.service.worker import MissionWorker
from orchestrator.store import open_store
from sim.adapter import SimAdapter
from sim.scenario import load_scenario
from tests.service.conftest import GOAL

ORDER = MissionOrder.from_payload(GOAL["orders"][0])


def decisions(store, mission_id: str) -> list[tuple[str, dict]]:
    out = []
    for r in store.read_stream(f"mission-{mission_id}", decode=False):
        # input_hash covers the PDDL text, which names the mission
        payload = {k: v for k, v in r.payload.items() if k not in ("wall_time", "mission_id", "plan_id", "input_hash")}
        out.append((r.event_type, r.sim_time, repr(sorted(payload.items())).replace(mission_id, "M")))
    return out


LAB = SimulatedFleet("lab", seed=1)


def test_two_goals_for_one_robot_run_one_after_the_other_and_decide_as_alone(tmp_path):
    alone = open_store(f"sqlite:///{tmp_path / 'alone.db'}")
    # What the worker's simulation of m_one is: the lab where the shipped world has things, its seed.
    sim = SimAdapter.from_scenario(
        scenario_at(load_scenario("lab"), WorldModel.lab(), "idmind"), mission_seed(1, "m_one")
    )
    solo = MissionRunner(alone, sim, mission_id="m_solo", robot="idmind", orders=[ORDER]).run()
    store = open_store(f"sqlite:///{tmp_path / 'worker.db'}")
    goal = GoalIn.model_validate(GOAL)
    for mission_id in ("m_one", "m_two"):
        accept_goal(store, goal.model_copy(update={"mission_id": mission_id}), PolicyConfigured())
    worker = MissionWorker(store, LAB)
    stop = threading.Event()
    worker.discover()
    assert sorted(worker.running) == ["m_one"]  # idmind is busy: m_two waits its turn
    while "m_one" in worker.running:
        worker.tick_round(stop)
        assert "m_two" not in worker.running
    worker.discover()
    assert sorted(worker.running) == ["m_two"]
    while worker.running:
        worker.tick_round(stop)
    # The goal batch differs only in sim time: the API accepts it before the mission's clock starts.
    expected = decisions(alone, "m_solo")
    got = decisions(store, "m_one")
    assert [g[0] for g in got[:3]] == ["PolicyConfigured", "GoalAccepted", "SimulationStarted"]
    assert got[0][1] is None
    assert got[3:] == expected[2:]
    # m_two plans on the world m_one left: box_1 is at workstation_1 already, nothing to do.
    two = [r.event for r in store.read_stream("mission-m_two")]
    plan = next(e for e in two if type(e).__name__ == "PlanProduced")
    assert plan.actions == () and type(two[-2]).__name__ == "MissionCompleted"
    assert worker.stats.ticks > solo.ticks
    alone.close()
    store.close()


def test_a_goal_the_runner_cannot_start_is_aborted_with_the_reason(tmp_path):
    store = open_store(f"sqlite:///{tmp_path / 'log.db'}")
    goal = GoalIn.model_validate(dict(GOAL, robot="ghost", mission_id="g"))
    accept_goal(store, goal, PolicyConfigured())  # the API would have refused it; the log may hold anything
    worker = MissionWorker(store, LAB)
    worker.discover()
    (last,) = store.read_stream("mission-g")[-1:]
    assert last.event_type == "MissionAborted" and "ghost" in last.event.reason
    assert not worker.running
    store.close()


def test_a_paced_worker_keeps_sim_time_to_sim_speed_times_wall_time(tmp_path):
    store = open_store(f"sqlite:///{tmp_path / 'log.db'}")
    accept_goal(store, GoalIn.model_validate(dict(GOAL, mission_id="paced")), PolicyConfigured())
    worker = MissionWorker(store, LAB, sim_speed=20.0)
    worker.discover()
    stop = threading.Event()
    timer = threading.Timer(1.0, stop.set)
    timer.start()
    while not stop.is_set():
        worker.tick_round(stop)
    sim_time = worker.running["paced"].adapter.now()
    worker.halt_all()
    # 1 s of wall time at x20: never ahead of 20 sim seconds (a loaded machine may lag behind).
    assert 2.0 < sim_time <= 20.0 + 0.1
    store.close()


def test_when_the_worker_fails_the_daemon_stops_with_an_error_and_records_why(tmp_path):
    from orchestrator.errors import OrchestratorError, StoreUnavailable
    from orchestrator.service.config import load_config
    from orchestrator.service.server import Daemon

    db_url = f"sqlite:///{tmp_path / 'log.db'}"
    daemon = Daemon(load_config(environ={}, overrides={"database.url": db_url, "http.port": 0}))

    def unreadable_log() -> None:
        raise StoreUnavailable("the log went away")

    daemon.worker.discover = unreadable_log
    errors: list[BaseException] = []

    def serve() -> None:
        try:
            daemon.serve()
        except OrchestratorError as exc:
            errors.append(exc)

    thread = threading.Thread(target=serve)
    thread.start()
    thread.join(60)
    assert not thread.is_alive() and "worker failed" in str(errors[0])
    with open_store(db_url) as store:
        stopped = store.read_stream("system")[-1].event
    assert stopped.reason == "error: StoreUnavailable: the log went away"


def test_a_mission_started_by_an_older_version_without_its_simulation_is_aborted_as_interrupted(tmp_path):
    from orchestrator.events import TreeTicked
    from orchestrator.service.worker import INTERRUPTED
    from orchestrator.store import ANY_VERSION

    store = open_store(f"sqlite:///{tmp_path / 'log.db'}")
    accept_goal(store, GoalIn.model_validate(dict(GOAL, mission_id="old")), PolicyConfigured())
    store.append("mission-old", [TreeTicked("old", 1, 0, ())], ANY_VERSION, correlation_id="old")
    worker = MissionWorker(store, LAB)
    worker.discover()
    last = store.read_stream("mission-old")[-1]
    assert last.event_type == "MissionAborted" and last.event.reason == INTERRUPTED
    assert not worker.running and worker.stats.missions_interrupted == 1
    store.close()
