"""FleetWorker without HTTP: one world for every robot, a robot's goals one after the other, pace, failures."""

from __future__ import annotations

import threading
import time

import pytest

from orchestrator.errors import OrchestratorError
from orchestrator.events import PolicyConfigured, TreeTicked
from orchestrator.replay import verify
from orchestrator.runtime.worker import FleetSource, FleetWorker
from orchestrator.service.goals import GoalIn, accept_goal
from orchestrator.store import ANY_VERSION, EventStore, open_store
from orchestrator.vocabulary import WORLD_STREAM
from tests.service.conftest import GOAL

LAB = FleetSource("lab", seed=1)


def _until(worker: FleetWorker, done, limit: float = 3600.0) -> None:
    stop = threading.Event()
    worker.heartbeat()
    while not done():
        worker.step(stop)
        if worker.wall() - worker._beat > worker.heartbeat_every:
            worker.heartbeat()
        assert worker.stats.sim_time < limit, "the missions did not end in time"


def _ended(store, *missions: str) -> bool:
    return all(
        any(
            r.event_type in ("MissionCompleted", "MissionAborted")
            for r in store.read_stream(f"mission-{m}", decode=False)
        )
        for m in missions
    )


def test_two_goals_for_one_robot_run_one_after_the_other_in_one_world(tmp_path):
    store = open_store(f"sqlite:///{tmp_path / 'log.db'}")
    goal = GoalIn.model_validate(GOAL)
    for mission_id in ("m_one", "m_two"):
        accept_goal(store, goal.model_copy(update={"mission_id": mission_id}), PolicyConfigured())
    worker = FleetWorker(store, LAB, pace=0.0)
    worker.heartbeat()
    assert sorted(worker.drivers) == ["m_one"]  # idmind is busy: m_two waits its turn
    _until(worker, lambda: _ended(store, "m_one"))
    worker.heartbeat()
    assert sorted(worker.drivers) == ["m_two"]
    _until(worker, lambda: _ended(store, "m_two"))
    one = [r for r in store.read_stream("mission-m_one")]
    two = [r for r in store.read_stream("mission-m_two")]
    assert one[-2].event_type == "MissionCompleted" and two[-2].event_type == "MissionCompleted"
    # m_two plans on the world m_one left: box_1 is at workstation_1 already, nothing to do; the
    # world's clock went on from m_one's end.
    plan = next(r.event for r in two if r.event_type == "PlanProduced")
    assert plan.actions == () and two[2].sim_time >= one[-1].sim_time
    (world,) = [r for r in store.read_stream("simulation") if r.event_type == "WorldStarted"]
    assert world.event.scenario == "lab" and world.event.pace == 0.0
    assert all(r.identical for r in verify(store))
    store.close()


def test_a_goal_the_world_cannot_serve_is_aborted_with_the_reason(tmp_path):
    store = open_store(f"sqlite:///{tmp_path / 'log.db'}")
    goal = GoalIn.model_validate(dict(GOAL, robot="ghost", mission_id="g"))
    accept_goal(store, goal, PolicyConfigured())  # the API would have refused it; the log may hold anything
    worker = FleetWorker(store, LAB, pace=0.0)
    worker.heartbeat()
    (last,) = store.read_stream("mission-g")[-1:]
    assert last.event_type == "MissionAborted" and "ghost" in last.event.reason
    assert not worker.drivers
    store.close()


def test_a_goal_posted_to_an_idle_fleet_starts_in_the_next_step_not_at_the_next_heartbeat(tmp_path):
    store = open_store(f"sqlite:///{tmp_path / 'log.db'}")
    worker = FleetWorker(store, LAB, pace=0.0)
    worker.heartbeat()  # the only heartbeat: every later look for work is the log's doing
    stop = threading.Event()
    for _ in range(50):
        worker.step(stop)
    goal = GoalIn.model_validate(GOAL)
    back = goal.model_copy(update={"orders": [goal.orders[0].model_copy(update={"destination": "workstation_2"})]})
    accept_goal(store, goal.model_copy(update={"mission_id": "m_one"}), PolicyConfigured())
    accept_goal(store, back.model_copy(update={"mission_id": "m_two"}), PolicyConfigured())
    posted = worker.stats.sim_time
    worker.step(stop)  # reads the goals, takes up the first of idmind's
    assert sorted(worker.drivers) == ["m_one"]
    while not _ended(store, "m_one", "m_two"):
        worker.step(stop)
        assert worker.stats.sim_time < posted + 3600, "the missions did not end"
    one, two = (store.read_stream(f"mission-{m}") for m in ("m_one", "m_two"))
    first_tick = [next(r.sim_time for r in stream if r.event_type == "TreeTicked") for stream in (one, two)]
    # each starts within a few tick periods: m_one of its goal, m_two of m_one's end freeing idmind
    assert first_tick[0] <= posted + 0.25 and first_tick[1] <= one[-1].sim_time + 0.25
    assert [s[-2].event_type for s in (one, two)] == ["MissionCompleted", "MissionCompleted"]
    assert all(r.identical for r in verify(store))
    store.close()


def test_a_paced_world_keeps_sim_time_to_pace_times_wall_time(tmp_path):
    store = open_store(f"sqlite:///{tmp_path / 'log.db'}")
    accept_goal(store, GoalIn.model_validate(dict(GOAL, mission_id="paced")), PolicyConfigured())
    worker = FleetWorker(store, LAB, pace=20.0)
    worker.heartbeat()
    stop = threading.Event()
    began = time.monotonic()
    worker.step(stop)  # the pace counts from the first step
    while time.monotonic() - began < 2.0:
        worker.step(stop)
    wall = time.monotonic() - began
    # 2 s of wall time at x20: never ahead of 40 sim seconds (a loaded machine may lag behind, and
    # after a stall shorter than a second -- the first plan -- the world catches up).
    assert 4.0 < worker.stats.sim_time <= 20.0 * wall + 0.2
    store.close()


def test_when_the_worker_fails_the_daemon_stops_with_an_error_and_records_why(tmp_path):
    from orchestrator.service.config import load_config
    from orchestrator.service.server import Daemon

    db_url = f"sqlite:///{tmp_path / 'log.db'}"
    daemon = Daemon(load_config(environ={}, overrides={"database.url": db_url, "http.port": 0, "fleet.pace": 0.0}))

    def broken() -> None:
        raise RuntimeError("a bug in the worker")

    daemon.worker.heartbeat = broken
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
    assert stopped.reason == "error: RuntimeError: a bug in the worker"


def test_a_mission_logged_by_an_older_runtime_is_aborted_with_why_it_cannot_be_taken_up(tmp_path):
    store = open_store(f"sqlite:///{tmp_path / 'log.db'}")
    accept_goal(store, GoalIn.model_validate(dict(GOAL, mission_id="old")), PolicyConfigured())
    store.append("mission-old", [TreeTicked("old", 1, 0, (), 0)], ANY_VERSION, correlation_id="old")
    worker = FleetWorker(store, LAB, pace=0.0)
    worker.heartbeat()
    last = store.read_stream("mission-old")[-1]
    assert last.event_type == "MissionAborted" and "cannot be re-derived" in last.event.reason
    store.close()


@pytest.mark.slow
def test_a_help_request_nobody_answers_times_out_and_the_mission_goes_on(tmp_path):
    from tests.mission.helpers import scenario_file

    # The warehouse's operator never comes: the load fails and the mission asks a human for help.
    scenario = scenario_file(
        tmp_path,
        "absent",
        "operators:\n  - {name: operator_warehouse_1, location: warehouse_1, patience: 5}\n"
        "  - {name: operator_workstation_1, location: workstation_1}\n"
        "faults:\n  - {at: 0.0, type: operator_absent, operator: operator_warehouse_1}\n",
        base="scenario.yaml",
    )
    store = open_store(f"sqlite:///{tmp_path / 'log.db'}")
    policy = PolicyConfigured(help_timeout=30.0, global_recovery_attempts=0)
    accept_goal(store, GoalIn.model_validate(dict(GOAL, mission_id="h")), policy)
    worker = FleetWorker(store, FleetSource(scenario), pace=0.0)
    _until(worker, lambda: _ended(store, "h"))
    stream = store.read_stream("mission-h")
    asked = [r for r in stream if r.event_type == "HelpRequested"]
    timed_out = [r for r in stream if r.event_type == "HelpTimedOut"]
    assert asked and timed_out and timed_out[0].event.request_id == asked[0].event.request_id
    assert timed_out[0].sim_time - asked[0].sim_time == pytest.approx(30.0, abs=0.11)
    assert all(r.identical for r in verify(store))
    store.close()


class _OnlyTheProtocol:
    """A world that offers nothing but `runtime.world.World`: the worker must need nothing else."""

    def __init__(self, inner) -> None:
        self._inner = inner
        self.steps = 0

    position = property(lambda self: self._inner.position)
    resumed = property(lambda self: self._inner.resumed)
    now = property(lambda self: self._inner.now)

    def step_to(self, t, records=None):
        self.steps += 1
        self._inner.step_to(t, records)

    def catch_up_to(self, t):
        self._inner.catch_up_to(t)


def test_the_worker_drives_any_world_its_factory_makes(tmp_path):
    store = open_store(f"sqlite:///{tmp_path / 'log.db'}")
    accept_goal(store, GoalIn.model_validate(dict(GOAL, mission_id="m_bridge")), PolicyConfigured())
    made: list[_OnlyTheProtocol] = []

    def bridge(store, fence):
        made.append(_OnlyTheProtocol(worker._simulated_world(store, fence)))
        return made[-1]

    worker = FleetWorker(store, LAB, pace=0.0, world_factory=bridge)
    _until(worker, lambda: _ended(store, "m_bridge"))
    assert len(made) == 1 and made[0].steps > 0 and worker.world is made[0]
    assert store.read_stream("mission-m_bridge")[-2].event_type == "MissionCompleted"
    assert all(r.identical for r in verify(store))
    store.close()

    def halt(self):
        self._inner.halt()


class _Outages:
    """The real store, with the database away at chosen writes: before a write lands, and after it
    landed but before its answer came back (the writer cannot tell which)."""

    def __init__(self, store, before: set[int], after: set[int]) -> None:
        self._store, self._before, self._after = store, before, after
        self.writes = 0

    def __getattr__(self, name):
        return getattr(self._store, name)

    def append_batch(self, items, **kwargs):
        from orchestrator.errors import StoreUnavailable

        self.writes += 1
        if self.writes in self._before:
            raise StoreUnavailable("the database went away (test)")
        positions = self._store.append_batch(items, **kwargs)
        if self.writes in self._after:
            raise StoreUnavailable("the answer was lost (test)")
        return positions


def _shift(store, mission_id: str) -> list[tuple]:
    return [
        (r.stream_id, r.event_type, r.sim_time, {k: v for k, v in r.payload.items() if k not in ("wall_time", "host")})
        for r in store.read_all(decode=False)
        if r.stream_id not in ("system", "simulation") and r.event_type != "WorldLoaded"
    ]


def test_writes_lost_to_a_database_outage_are_retried_and_land_once(tmp_path):
    logs = []
    for name, before, after in (("calm", set(), set()), ("outages", {5, 9, 23, 40}, {7, 16, 31})):
        store = open_store(f"sqlite:///{tmp_path / f'{name}.db'}")
        flaky = _Outages(store, before, after)
        accept_goal(store, GoalIn.model_validate(dict(GOAL, mission_id="m")), PolicyConfigured())
        worker = FleetWorker(flaky, LAB, pace=0.0)
        stop = threading.Event()
        worker.heartbeat()
        while not _ended(store, "m"):
            worker._retry(lambda w=worker, s=stop: w.step(s))
        assert worker.stats.store_retries == len(before) + len(after)
        logs.append(_shift(store, "m"))
        assert all(r.identical for r in verify(store))
        store.close()
    calm, outages = logs
    assert len(outages) == len(calm) and outages == calm


def test_a_world_owner_that_stops_in_good_order_leaves_a_snapshot_the_next_owner_restores(tmp_path):
    store = open_store(f"sqlite:///{tmp_path / 'log.db'}")
    accept_goal(store, GoalIn.model_validate(dict(GOAL, mission_id="m")), PolicyConfigured())
    first = FleetWorker(store, LAB, pace=0.0)
    stop = threading.Event()
    first.heartbeat()
    while first.stats.sim_time < 25.0:
        first.step(stop)
    first.stop_work()
    (halted,) = [r for r in store.read_stream("simulation") if r.event_type == "WorldSnapshot"][-1:]
    assert halted.sim_time == pytest.approx(first.stats.sim_time)  # at the halt, not at the last 60 s mark
    second = FleetWorker(store, LAB, pace=0.0)
    _until(second, lambda: _ended(store, "m"))
    taken = [r for r in store.read_stream("simulation") if r.event_type == "WorldStarted"][-1]
    assert taken.event.restored_from == halted.position and taken.sim_time == halted.sim_time
    assert store.read_stream("mission-m")[-2].event_type == "MissionCompleted"
    assert all(r.identical for r in verify(store))
    store.close()


def test_a_new_world_owner_folds_the_missions_it_takes_up_one_a_step_and_its_robots_move_meanwhile(tmp_path):
    """A worker taking over the world and every mission of a dead one must not hold the world still while it
    folds them all: it folds one a step, the world steps in between, and each mission ends as it would."""
    from orchestrator.runtime.claims import LeasedClaims
    from orchestrator.runtime.lab_fleet import fleet_names, load_fleet_world, write_fleet_scenario

    robots = fleet_names(3)
    store = open_store(f"sqlite:///{tmp_path / 'log.db'}")
    load_fleet_world(store, robots)
    source = FleetSource(str(write_fleet_scenario(tmp_path, robots)), seed=1)
    for k, robot in enumerate(robots, start=1):
        order = {"order_id": "o1", "component_type": "box", "component": f"box_ws2_{k:02d}",
                 "destination": "workstation_1"}  # fmt: skip
        accept_goal(store, GoalIn.model_validate({"robot": robot, "mission_id": f"m{k}", "orders": [order]}),
                    PolicyConfigured())  # fmt: skip
    stop = threading.Event()
    first = FleetWorker(store, source, worker_id="first", claims=LeasedClaims(store, ttl=0.3), pace=0.0)
    first.heartbeat()
    while first.stats.sim_time < 20.0:
        first.step(stop)
    assert len(first.drivers) == 3
    time.sleep(0.4)  # the first worker dies: its leases run out
    second = FleetWorker(store, source, worker_id="second", claims=LeasedClaims(store, ttl=60), pace=0.0)
    second.heartbeat()
    assert second.world is not None and len(second.drivers) == 1  # the world taken, one mission folded
    second.step(stop)
    assert len(second.drivers) == 2 and second.stats.world_steps == 1  # the world stepped before the next fold
    second.step(stop)
    assert len(second.drivers) == 3 and second.stats.world_steps == 2 and second.stats.missions_resumed == 3
    _until(second, lambda: not second.drivers)
    ends = [
        r.event_type for r in store.read_all(decode=False) if r.event_type in ("MissionCompleted", "MissionAborted")
    ]
    assert ends == ["MissionCompleted"] * 3
    assert all(report.identical for report in verify(store)), "every mission re-derives, takeover included"


def _fleet_taking_a_box_each(tmp_path, count: int) -> tuple[list[str], EventStore, FleetWorker]:
    """`count` lab robots, each with a goal for "a box" to workstation_1, and a worker at pace max."""
    from orchestrator.runtime.lab_fleet import fleet_names, load_fleet_world, write_fleet_scenario

    robots = fleet_names(count)
    store = open_store(f"sqlite:///{tmp_path / 'log.db'}")
    load_fleet_world(store, robots)
    scenario = write_fleet_scenario(tmp_path, robots)
    for k, robot in enumerate(robots):
        goal = {"robot": robot, "mission_id": f"m{k}", "orders": [{"order_id": "o1", "component_type": "box",
                "destination": "workstation_1"}]}  # fmt: skip
        accept_goal(store, GoalIn.model_validate(goal), PolicyConfigured())
    return robots, store, FleetWorker(store, FleetSource(str(scenario)), pace=0.0)


def test_missions_that_plan_in_the_same_step_never_hold_the_same_component(tmp_path):
    robots, store, worker = _fleet_taking_a_box_each(tmp_path, 3)
    worker.heartbeat()
    stop = threading.Event()
    while len(reservations := _first_reservations(store)) < len(robots):
        worker.step(stop)
        assert worker.stats.sim_time < 60.0, reservations
    # Each plans "a box" the same moment: the planner's nearest is the same for all, so without seeing the
    # reservations of the missions ticked before it in the step every one would plan for it.
    held = [c for components in reservations.values() for c in components]
    assert len(held) == len(robots) and len(set(held)) == len(held), reservations
    store.close()


def _first_reservations(store) -> dict[str, list[str]]:
    first: dict[str, list[str]] = {}
    for r in store.read_stream(WORLD_STREAM, decode=False):
        if r.event_type == "ComponentsReserved" and r.payload["components"]:
            first.setdefault(r.payload["mission_id"], r.payload["components"])
    return first


def test_two_workers_that_plan_for_one_component_at_once_leave_it_to_the_first_reservation(tmp_path):
    # Each mission's tick is written only after every mission of the step has ticked, as if each ran on
    # a worker of its own and all decided at the same instant: none sees the others' reservations.
    from orchestrator.mission.state import MissionOrder
    from orchestrator.runtime.appends import commit
    from orchestrator.runtime.lab_fleet import fleet_names, load_fleet_world, write_fleet_scenario
    from orchestrator.runtime.lockstep import Lockstep
    from orchestrator.runtime.world_host import WorldHost
    from sim.scenario import load_scenario

    robots = fleet_names(3)
    store = open_store(f"sqlite:///{tmp_path / 'log.db'}")
    load_fleet_world(store, robots)
    path = str(write_fleet_scenario(tmp_path, robots))
    world = WorldHost.start(store, load_scenario(path), 1, pace=0.0, source=path)
    deferred: list = []
    loop = Lockstep(
        store, world, writer=lambda driver, batches, command_id: deferred.append((driver, batches, command_id))
    )
    order = MissionOrder.from_payload({"order_id": "o1", "component_type": "box", "destination": "workstation_1"})
    for k, robot in enumerate(robots):
        loop.start_mission(f"m{k}", robot, [order], PolicyConfigured())
    while loop.drivers and loop.now < 1800.0:
        loop.step()
        for driver, batches, command_id in deferred:
            commit(store, batches, correlation_id=driver.mission_id, command_id=command_id)
        deferred.clear()
    first = _first_reservations(store)
    held = [components[0] for components in first.values()]
    assert len(set(held)) == 1, first  # the race: every mission planned for the same nearest box
    records = store.read_all(decode=False)
    losers = [
        r.payload["mission_id"] for r in records
        if r.event_type == "FailureDetected" and "which reserved it first" in r.payload["symptom"]
    ]  # fmt: skip
    # m0's reservation came first: it keeps the box; m1 and m2 then race for the next one, and m1 keeps that.
    assert sorted(losers) == ["m1", "m2", "m2"]
    loaded = [
        r.payload["args"] for r in records
        if r.event_type == "ActionStarted" and r.payload["action"] == "wait_until_loading"
    ]  # fmt: skip
    ends = [r.event_type for r in records if r.event_type in ("MissionCompleted", "MissionAborted")]
    assert ends == ["MissionCompleted"] * 3, ends
    assert len(loaded) == 3, loaded  # each box loaded once: the losers planned other boxes before driving
    # wait_until_loading (l, o, r): three boxes, all from the contested box's workstation, which has others.
    places, boxes = {args[0] for args in loaded}, {args[1] for args in loaded}
    assert len(boxes) == 3 and len(places) == 1, loaded
    assert all(report.identical for report in verify(store)), "every mission re-derives, the race included"
    store.close()


def test_five_missions_deciding_at_once_as_on_five_workers_all_get_a_box_of_their_own(tmp_path):
    """Each of five robots takes "a box" at the same instant, and each mission's tick is written only after
    every mission of the step ticked (as if each ran on a worker of its own). Every loser of a race learns
    it at its next tick and plans another box, a box recovery chose for it included. Before, a chosen box
    was not watched: robots drove to it, found it on the winner, and one aborted ("no feasible plan")
    when its plan named a box another robot carried."""
    robots, store, worker = _fleet_taking_a_box_each(tmp_path, 5)
    write, deferred = worker.loop.writer, []
    worker.loop.writer = lambda driver, batches, command_id: deferred.append((driver, batches, command_id))
    stop = threading.Event()
    worker.heartbeat()
    while not _ended(store, *(f"m{k}" for k in range(len(robots)))):
        worker.step(stop)
        for tick in deferred:
            write(*tick)
        deferred.clear()
        assert worker.stats.sim_time < 1800.0, "the missions did not end in time"
    records = store.read_all(decode=False)
    ends = [r.event_type for r in records if r.event_type in ("MissionCompleted", "MissionAborted")]
    assert ends == ["MissionCompleted"] * len(robots), [r.payload for r in records if r.event_type == "MissionAborted"]
    symptoms = [r.payload["symptom"] for r in records if r.event_type == "FailureDetected"]
    assert any("which reserved it first" in s for s in symptoms), symptoms  # the race was run
    assert not any("(world model: amr_" in s or "(world model: idmind" in s for s in symptoms), symptoms
    loaded = [
        r.payload["args"][1] for r in records
        if r.event_type == "ActionStarted" and r.payload["action"] == "wait_until_loading"
    ]  # fmt: skip
    assert len(loaded) == len(set(loaded)) == len(robots), loaded  # no robot drove to a box another took
    assert all(report.identical for report in verify(store)), "every mission re-derives, the races included"
    store.close()


def test_a_robot_left_carrying_a_box_by_an_aborted_mission_delivers_it_in_its_next_mission(tmp_path):
    """The first mission runs out of sim time with box_1 on the robot; the next one for box_1 must know the
    robot carries it (before, its planning world had no box_1 anywhere and it aborted: no feasible plan)."""
    store = open_store(f"sqlite:///{tmp_path / 'log.db'}")
    accept_goal(store, GoalIn.model_validate(dict(GOAL, mission_id="m1")), PolicyConfigured(max_sim_time=80.0))
    accept_goal(store, GoalIn.model_validate(dict(GOAL, mission_id="m2")), PolicyConfigured())
    worker = FleetWorker(store, LAB, pace=0.0)
    _until(worker, lambda: _ended(store, "m1", "m2"))
    records = store.read_all()
    loaded = [r.event for r in records if r.event_type == "InventoryChanged" and r.event.component == "box_1"]
    assert [e.location for e in loaded] == ["idmind", "workstation_1"]  # loaded by m1, unloaded by m2
    assert store.read_stream("mission-m1")[-2].event.reason == "sim time limit 80 s reached"
    assert store.read_stream("mission-m2")[-2].event_type == "MissionCompleted"
    (plan,) = [r.event for r in store.read_stream("mission-m2") if r.event_type == "PlanProduced"]
    names = [a[0] for a in plan.actions]
    assert "wait_until_loading" not in names and ["wait_until_unload", "workstation_1", "box_1", "idmind"] in [
        list(a) for a in plan.actions
    ]
    assert all(r.identical for r in verify(store))
    store.close()


def test_a_robot_that_docked_in_its_last_mission_undocks_first_in_the_next(tmp_path):
    """The world model takes the docked state from the pose reports, so a mission starts from how the
    robot stands, not from how the scenario started it (here undocked, then docked by its first mission)."""
    from orchestrator.resources import data_path

    scenario = tmp_path / "undocked.yaml"
    scenario.write_text(
        f"name: undocked\nbase: {data_path('domains', 'lab', 'scenario.yaml')}\n"
        "robots:\n  - {name: idmind, start: workstation_2, docked: false}\n"
    )
    store = open_store(f"sqlite:///{tmp_path / 'log.db'}")
    worker = FleetWorker(store, FleetSource(str(scenario), seed=1), pace=0.0)
    goal = GoalIn.model_validate(GOAL)
    for mission_id, destination in (("m1", "workstation_1"), ("m2", "workstation_3")):
        order = goal.orders[0].model_copy(update={"destination": destination})
        accept_goal(store, goal.model_copy(update={"mission_id": mission_id, "orders": [order]}), PolicyConfigured())
    _until(worker, lambda: _ended(store, "m1", "m2"))
    plans = {
        m: [
            [a[0] for a in r.event.actions] for r in store.read_stream(f"mission-{m}") if r.event_type == "PlanProduced"
        ]
        for m in ("m1", "m2")
    }
    assert plans["m1"][0][0] == "move_base" and plans["m1"][0][-1] == "dock"  # it started undocked
    assert plans["m2"] == [["undock", *plans["m1"][0]]]  # one plan: no "is docked: undock first" failure
    assert store.read_stream("mission-m2")[-2].event_type == "MissionCompleted"
    assert all(r.identical for r in verify(store))
    store.close()


def test_a_component_a_scenario_catalogues_but_holds_nowhere_may_be_ordered_and_is_fetched_elsewhere(tmp_path):
    """A scenario of one's own (no world.ttl beside it): its catalogue's box_9 is in the world model, at no
    location, so a goal may name it (the API's catalogue) and recovery fetches an equivalent box."""
    from orchestrator.knowledge.world import WorldModel
    from orchestrator.resources import data_path
    from orchestrator.service.goals import WorldCatalog

    scenario = tmp_path / "catalogued.yaml"
    scenario.write_text(
        f"name: catalogued\nbase: {data_path('domains', 'lab', 'scenario.yaml')}\ncatalogue:\n  box_9: box\n"
    )
    store = open_store(f"sqlite:///{tmp_path / 'log.db'}")
    worker = FleetWorker(store, FleetSource(str(scenario), seed=1), pace=0.0)
    worker.heartbeat()
    catalog = WorldCatalog(WorldModel.from_store(store))
    order = {"order_id": "o1", "component_type": "box", "component": "box_9", "destination": "workstation_1"}
    goal = GoalIn.model_validate({"robot": "idmind", "mission_id": "m9", "orders": [order]})
    assert catalog.goal_problems(goal) == [] and catalog.facts["box_9"].location is None
    accept_goal(store, goal, PolicyConfigured())
    _until(worker, lambda: _ended(store, "m9"))
    stream = store.read_stream("mission-m9")
    decided = [r.event for r in stream if r.event_type == "RecoveryDecided"]
    assert decided and decided[0].strategy == "ChangeForEquivalentTask"
    assert stream[-2].event_type == "MissionCompleted" and stream[-2].event.delivered == ("o1",)
    assert all(r.identical for r in verify(store))
    store.close()
