"""A scenario's `orders:` make a mission: the goal at 0 s, later orders and orders that come with a failure."""

from __future__ import annotations

import pytest

from orchestrator.errors import ConfigurationError
from orchestrator.runtime.cases import CaseStudy, case_4_2, scenario_orders
from tests.mission.helpers import events, run, scenario_file, store_at


def test_case_4_2_takes_its_orders_from_its_scenario_the_cylinder_with_the_failure(tmp_path):
    case = case_4_2("m")
    assert [o.order_id for o in case.orders] == ["order_1"] and case.robot == "idmind"
    with store_at(tmp_path) as store:
        result = run(case, store)
        stream = store.read_stream("mission-m")
        (failure,) = [r for r in stream if r.event_type == "FailureDetected"]
        (added,) = [r for r in stream if r.event_type == "OrderAdded"]
        assert added.payload["order"]["order_id"] == "order_2" and added.payload["order"]["priority"] == "HighPriority"
        assert abs(added.sim_time - failure.sim_time - 0.1) < 1e-6  # "at the same time" as the failure
        assert sorted(result.delivered) == ["order_1", "order_2"]


def test_an_order_later_in_the_scenario_arrives_at_its_time_and_is_merged_into_the_plan(tmp_path):
    body = (
        "orders:\n"
        "  - {at: 0, id: o1, component_type: box, component: box_1, destination: workstation_1, robot: idmind}\n"
        "  - {at: 30, id: o2, component_type: cylinder, destination: workstation_2, robot: idmind,\n"
        "     priority: HighPriority}\n"
    )
    scenario = scenario_file(tmp_path, "later", body, base="scenario.yaml")
    orders = scenario_orders(scenario, "later")
    assert [o.order_id for o in orders.goal] == ["o1"] and [i.at for i in orders.inputs] == [30.0]
    case = CaseStudy(
        name="later", scenario=scenario, mission_id="later", robot=orders.robot, orders=orders.goal,
        inputs=orders.inputs,
    )  # fmt: skip
    with store_at(tmp_path) as store:
        result = run(case, store)
        plans = events(store, "later", "PlanProduced")
        assert len(plans) == 2 and any(a[2] == "cylinder_1" for a in plans[1].actions if a[0] == "wait_until_loading")
        assert sorted(result.delivered) == ["o1", "o2"]


def test_orders_for_two_robots_are_not_one_mission(tmp_path):
    body = (
        "orders:\n"
        "  - {at: 0, id: o1, component_type: box, destination: workstation_1, robot: idmind}\n"
        "  - {at: 0, id: o2, component_type: box, destination: workstation_2, robot: r2}\n"
        "robots:\n  - {name: idmind, start: dock}\n  - {name: r2, start: workstation_3}\n"
    )
    scenario = scenario_file(tmp_path, "two", body, base="scenario.yaml")
    with pytest.raises(ConfigurationError, match="must name one robot for one mission"):
        scenario_orders(scenario, "two")
