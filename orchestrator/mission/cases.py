"""The paper's two case studies as runnable missions on the simulated lab of Fig. 11.

4.1 (ObjectNotFound): the order wants box_1, which the inventory expects at
warehouse_1; 0.1 s after the plan of Fig. 6 is dispatched, the warehouse's stock
check reports it absent (the robot "checks the world model before moving"), so the
box is fetched from the workstation Listings 1-2 and Eq. (1)-(2c) choose.
4.2 (PathPlanningProblem + a new order): a wall moves across the corridor to
warehouse_1 while the robot drives there; with the failure a HighPriority order
for a cylinder arrives, and the new plan serves both (Fig. 16).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

from orchestrator.events import (
    Event,
    FailureDetected,
    ObservationRecorded,
    OrderAdded,
    PolicyConfigured,
    SimulationStarted,
)
from orchestrator.knowledge.rules import RecoveryRules
from orchestrator.mission.runner import MissionResult, MissionRunner, Responder, ScheduledInput
from orchestrator.mission.state import MissionOrder
from orchestrator.store import ANY_VERSION, EventStore


@dataclass(frozen=True)
class CaseStudy:
    """A mission, the simulated world it runs in, and the inputs that arrive while it runs."""

    name: str
    scenario: str
    mission_id: str
    robot: str
    orders: tuple[MissionOrder, ...]
    inputs: tuple[ScheduledInput, ...] = ()
    responders: tuple[Responder, ...] = ()
    policy: PolicyConfigured = field(default_factory=PolicyConfigured)
    seed: int = 1
    max_sim_time: float = 1800.0


BOX_ORDER = MissionOrder("order_1", "workstation_1", "box", "box_1", 1, "HighPriority", "TightSchedule")
CYLINDER_ORDER = MissionOrder("order_2", "workstation_2", "cylinder", None, 1, "HighPriority", "TightSchedule")


def stock_report_missing(component: str, location: str, at: float) -> ScheduledInput:
    """A warehouse stock check saying `component` is not at `location`."""
    return ScheduledInput(
        at,
        "world",
        ObservationRecorded(
            f"{location}_inventory", "object_not_found", {"component": component, "location": location}
        ),
    )


def on_first(event_type: type[Event], make: Callable[[Event, float], Iterable[ScheduledInput]]) -> Responder:
    """A responder that fires once, on the first recorded event of `event_type`."""
    fired: list[bool] = []

    def respond(event: Event, now: float) -> Iterable[ScheduledInput]:
        if fired or not isinstance(event, event_type):
            return ()
        fired.append(True)
        return tuple(make(event, now))

    return respond


def case_4_1(mission_id: str = "case-4-1", seed: int = 1) -> CaseStudy:
    return CaseStudy(
        name="4.1 ObjectNotFound",
        scenario="case_4_1",
        mission_id=mission_id,
        robot="idmind",
        orders=(BOX_ORDER,),
        inputs=(stock_report_missing("box_1", "warehouse_1", 0.1),),
        seed=seed,
    )


def case_4_2(mission_id: str = "case-4-2", seed: int = 1) -> CaseStudy:
    box = MissionOrder("order_1", "workstation_1", "box", "box_1", 1, "LowPriority", "TightSchedule")

    def cylinder_order(event: Event, now: float) -> Iterable[ScheduledInput]:
        yield ScheduledInput(now + 0.1, f"mission-{mission_id}", OrderAdded(mission_id, CYLINDER_ORDER.payload()))

    return CaseStudy(
        name="4.2 PathPlanningProblem and a HighPriority order",
        scenario="case_4_2",
        mission_id=mission_id,
        robot="idmind",
        orders=(box,),
        responders=(on_first(FailureDetected, cylinder_order),),
        seed=seed,
    )


CASES: dict[str, Callable[..., CaseStudy]] = {"4.1": case_4_1, "4.2": case_4_2}


def run_case(case: CaseStudy, store: EventStore, *, rules: RecoveryRules | None = None, planner=None) -> MissionResult:
    """Run `case` in a fresh simulation of its scenario, logging everything to `store`."""
    from orchestrator.knowledge.bootstrap import ensure_world_loaded
    from sim.adapter import SimAdapter

    # Every file the run reads is read and checked before the first append, so a broken one
    # leaves the log as it was: the scenario, the rules, then the world (checked by ensure_world_loaded).
    adapter = SimAdapter.from_scenario(case.scenario, seed=case.seed)
    rules = rules or RecoveryRules.load()
    # What a what-if replay needs to re-create this run (orchestrator.replay), after the world it starts from.
    ensure_world_loaded(store)
    store.append(
        f"mission-{case.mission_id}",
        [SimulationStarted(case.mission_id, str(case.scenario), case.seed, case.max_sim_time)],
        ANY_VERSION,
        correlation_id=case.mission_id,
        sim_time=adapter.now(),
    )
    runner = MissionRunner(
        store,
        adapter,
        mission_id=case.mission_id,
        robot=case.robot,
        orders=case.orders,
        policy=case.policy,
        planner=planner,
        rules=rules,
        inputs=case.inputs,
        responders=case.responders,
        max_sim_time=case.max_sim_time,
    )
    return runner.run()
