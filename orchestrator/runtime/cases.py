"""The paper's two case studies as runnable missions on the simulated lab of Fig. 11.

4.1 (ObjectNotFound): the order wants box_1, which the inventory expects at
warehouse_1; 0.1 s after the plan of Fig. 6 is dispatched, the warehouse's stock
check reports it absent (the robot "checks the world model before moving"), so the
box is fetched from the workstation Listings 1-2 and Eq. (1)-(2c) choose.
4.2 (PathPlanningProblem + a new order): a wall moves across the corridor to
warehouse_1 while the robot drives there; with the failure a HighPriority order
for a cylinder arrives, and the new plan serves both (Fig. 16).
The orders come from each scenario's `orders:` (`scenario_orders`): those at 0 s are
the goal; a later one, or one `on: failure`, arrives as an OrderAdded, the event
`POST /missions/{id}/orders` records. Each runs in lockstep
(`orchestrator.runtime.lockstep`): the same seed, the same log.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from orchestrator.errors import ConfigurationError
from orchestrator.events import FailureDetected, ObservationRecorded, OrderAdded, PolicyConfigured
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


@dataclass(frozen=True, slots=True)
class ScenarioOrders:
    """A scenario's `orders:` as one mission's: its robot, its goal, and the orders that arrive later."""

    robot: str
    goal: tuple[MissionOrder, ...]
    inputs: tuple[ScheduledInput, ...] = ()
    responders: tuple[Responder, ...] = ()


def scenario_orders(scenario: str, mission_id: str) -> ScenarioOrders:
    """The orders of `scenario` (a shipped name or a file) for one mission: those at 0 s are its goal,
    a later one an OrderAdded at its time, one `on: failure` an OrderAdded `at` seconds after the
    mission's first failure. ConfigurationError names the scenario when they do not make one mission."""
    from sim.scenario import load_scenario

    specs = load_scenario(scenario).orders
    canonical = {o.order_id: MissionOrder.from_payload(o.as_order()) for o in specs}  # as the API records them
    robots = sorted({o.robot for o in specs if o.robot is not None})
    if len(robots) != 1:
        found = ", ".join(robots) or "none"
        raise ConfigurationError(f"scenario {scenario}: its orders must name one robot for one mission ({found})")
    goal = tuple(canonical[o.order_id] for o in specs if o.on is None and o.at == 0)
    if not goal:
        raise ConfigurationError(f"scenario {scenario}: no order at 0 s to be the mission's goal")
    stream = mission_stream(mission_id)
    inputs = tuple(
        ScheduledInput(o.at, stream, OrderAdded(mission_id, canonical[o.order_id].payload()))
        for o in specs
        if o.on is None and o.at > 0
    )

    def with_failure(order: dict, delay: float) -> Responder:
        return on_first(
            FailureDetected, lambda event, now: [ScheduledInput(now + delay, stream, OrderAdded(mission_id, order))]
        )

    responders = tuple(with_failure(canonical[o.order_id].payload(), o.at) for o in specs if o.on == "failure")
    return ScenarioOrders(robots[0], goal, inputs, responders)


def case_4_1(mission_id: str = "case-4-1", seed: int = 1) -> CaseStudy:
    orders = scenario_orders("case_4_1", mission_id)
    return CaseStudy(
        name="4.1 ObjectNotFound",
        scenario="case_4_1",
        mission_id=mission_id,
        robot=orders.robot,
        orders=orders.goal,
        inputs=(*orders.inputs, stock_report_missing("box_1", "warehouse_1", 0.1)),
        responders=orders.responders,
        seed=seed,
    )


def case_4_2(mission_id: str = "case-4-2", seed: int = 1) -> CaseStudy:
    orders = scenario_orders("case_4_2", mission_id)
    return CaseStudy(
        name="4.2 PathPlanningProblem and a HighPriority order",
        scenario="case_4_2",
        mission_id=mission_id,
        robot=orders.robot,
        orders=orders.goal,
        inputs=orders.inputs,
        responders=orders.responders,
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
