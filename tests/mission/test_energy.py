"""The plan's energy estimate against the simulator that spends the energy."""

from __future__ import annotations

from orchestrator.knowledge.world import WorldModel
from orchestrator.mission.energy import DEFAULT_ENERGY, charging_time, plan_demand
from orchestrator.runtime.cases import BOX_ORDER, CaseStudy
from sim.robot import RobotParams
from tests.mission.helpers import events, run, store_at


def test_the_energy_model_is_the_simulators():
    sim = RobotParams()
    assert (DEFAULT_ENERGY.drain_per_m, DEFAULT_ENERGY.drain_per_s, DEFAULT_ENERGY.charge_per_s) == (
        sim.drain_per_m,
        sim.drain_per_s,
        sim.charge_per_s,
    )


def test_the_estimate_errs_high_but_not_wildly_on_the_nominal_lab_mission(tmp_path):
    case = CaseStudy(name="nom", scenario="scenario", mission_id="nom", robot="idmind", orders=(BOX_ORDER,))
    with store_at(tmp_path) as store:
        run(case, store)
        (plan,) = events(store, "nom", "PlanProduced")
        poses = [r for r in store.read_stream("robot-idmind") if r.event_type == "ObservationRecorded"]
        stream = list(store.read_stream("mission-nom"))
        started = next(r.sim_time for r in stream if r.event_type == "ActionStarted")
        ended = next(r.sim_time for r in stream if r.event_type == "MissionCompleted")
    used = 1.0 - min(r.event.data["battery"] for r in poses)
    demand = plan_demand(plan.actions, WorldModel.lab(), (0.0, 0.0))
    assert used < demand.energy < 3 * used
    assert ended - started < demand.seconds < 3 * (ended - started)


def test_charging_time_follows_the_charge_rate():
    assert abs(charging_time(0.1, 0.35) - 0.25 / DEFAULT_ENERGY.charge_per_s) < 1e-9
    assert charging_time(0.5, 0.4) == 0.0
    assert abs(charging_time(0.9, 1.5) - 0.1 / DEFAULT_ENERGY.charge_per_s) < 1e-9
