"""The paper's two case studies as runnable missions on the simulated lab of Fig. 11.

4.1 (ObjectNotFound): the order wants box_1, which the inventory expects at
warehouse_1; 0.1 s after the plan of Fig. 6 is dispatched, the warehouse's stock
check reports it absent (the robot "checks the world model before moving"), so the
box is fetched from the workstation Listings 1-2 and Eq. (1)-(2c) choose.
4.2 (PathPlanningProblem + a new order): a wall moves across the corridor to
warehouse_1 while the robot drives there; with the failure a HighPriority order
for a cylinder arrives, and the new plan serves both (Fig. 16).
Each runs in lockstep (`orchestrator.runtime.lockstep`): the same seed, the same log.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

from orchestrator.events import Event, FailureDetected, ObservationRecorded, OrderAdded, PolicyConfigured
from orchestrator.knowledge.rules import RecoveryRules
from orchestrator.mission.state import MissionOrder
from orchestrator.runtime.lockstep import Lockstep, MissionEnd
from orchestrator.runtime.scripts import Responder, ScheduledInput, Script, on_first
from orchestrator.runtime.world_host import WorldHost
from orchestrator.store import EventStore
from orchestrator.vocabulary import WORLD_STREAM, mission_stream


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


BOX_ORDER = MissionOrder("order_1", "workstation_1", "box", "box_1", 1, "HighPriority", "TightSchedule")
CYLINDER_ORDER = MissionOrder("order_2", "workstation_2", "cylinder", None, 1, "HighPriority", "TightSchedule")


def stock_report_missing(component: str, location: str, at: float) -> ScheduledInput:
    """A warehouse stock check saying `component` is not at `location`."""
    return ScheduledInput(
        at,
        WORLD_STREAM,
        ObservationRecorded(
            f"{location}_inventory", "object_not_found", {"component": component, "location": location}
        ),
    )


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
        yield ScheduledInput(now + 0.1, mission_stream(mission_id), OrderAdded(mission_id, CYLINDER_ORDER.payload()))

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


def run_case(case: CaseStudy, store: EventStore, *, rules: RecoveryRules | None = None, planner=None) -> MissionEnd:
    """Run `case` in a fresh simulation of its scenario, in lockstep, logging everything to `store`."""
    from orchestrator.knowledge.bootstrap import ensure_world_loaded
    from sim.scenario import load_scenario

    # Every file the run reads is read and checked before the first append, so a broken one
    # leaves the log as it was: the scenario, the rules, then the world (checked by ensure_world_loaded).
    scenario = load_scenario(case.scenario)
    rules = rules or RecoveryRules.load()
    ensure_world_loaded(store)
    world = WorldHost.start(store, scenario, case.seed, pace=0.0, source=str(case.scenario))
    loop = Lockstep(
        store,
        world,
        tick_period=case.policy.tick_period,
        script=Script(case.inputs, case.responders),
        planner=planner,
        rules=rules,
    )
    loop.start_mission(case.mission_id, case.robot, case.orders, case.policy)
    loop.run()
    return loop.ended[case.mission_id]


__all__ = [
    "BOX_ORDER",
    "CASES",
    "CYLINDER_ORDER",
    "CaseStudy",
    "case_4_1",
    "case_4_2",
    "run_case",
    "stock_report_missing",
]
