"""The paper's case studies as deterministic replays through the simulator, asserting the decisions."""

from __future__ import annotations

import pytest

from orchestrator.runtime.cases import case_4_1, case_4_2
from tests.mission.helpers import events, log_digest, plans, run, store_at
from tests.paper_plans import FIG_6, FIG_15, FIG_16


@pytest.fixture(scope="module")
def run_4_1(tmp_path_factory):
    store = store_at(tmp_path_factory.mktemp("c41"))
    result = run(case_4_1("m41"), store)
    yield store, result
    store.close()


@pytest.fixture(scope="module")
def run_4_2(tmp_path_factory):
    store = store_at(tmp_path_factory.mktemp("c42"))
    result = run(case_4_2("m42"), store)
    yield store, result
    store.close()


def test_case_4_1_object_not_found_is_recovered_from_workstation_2(run_4_1):
    store, result = run_4_1
    assert plans(store, "m41")[0] == FIG_6
    (failure,) = events(store, "m41", "FailureDetected")
    assert failure.failure_kind == "ObjectNotFound"
    assert failure.task == ("wait_until_loading", "warehouse_1", "box_1", "idmind")
    (diagnosis,) = events(store, "m41", "FailureDiagnosed")
    assert diagnosis.taxonomy == ("ObjectNotFound", "InaccurateInventory", "TaskFailure")
    assert diagnosis.narrative == "EquivalentTaskExists"
    (decision,) = events(store, "m41", "RecoveryDecided")
    assert (decision.strategy, decision.rule) == ("ChangeForEquivalentTask", "Table2Rule2")
    equivalent = decision.details["equivalent"]
    # Table 3, from Listings 1 and 2 over the world model.
    assert equivalent["listing_1"] == {"workstation_1": 5, "workstation_2": 15, "workstation_3": 10}
    assert equivalent["listing_2"] == {"workstation_1": 20, "workstation_2": 10, "workstation_3": 5}
    distance = {c["location"]: c["distance"] for c in equivalent["candidates"]}
    assert distance["workstation_2"] < distance["workstation_3"]
    assert equivalent["chosen"] == "workstation_2"
    assert plans(store, "m41")[1] == FIG_15
    (adapted,) = events(store, "m41", "PlanAdapted")
    assert (adapted.old_plan_id, adapted.new_plan_id) == ("m41-p1", "m41-p2")
    assert result.outcome == "completed" and result.delivered == ("order_1",)
    (done,) = events(store, "m41", "MissionCompleted")
    assert done.delivered == ("order_1",)


def test_case_4_2_blocked_corridor_and_new_order_give_the_fig_16_plan(run_4_2):
    store, result = run_4_2
    assert plans(store, "m42")[0] == FIG_6
    (failure,) = events(store, "m42", "FailureDetected")
    assert failure.failure_kind == "PathPlanningProblem"
    assert failure.task == ("move_base", "dock", "warehouse_1", "idmind")
    (diagnosis,) = events(store, "m42", "FailureDiagnosed")
    assert diagnosis.taxonomy[:2] == ("PathPlanningProblem", "RobotNavigationFailures")
    assert diagnosis.narrative == "EnvironmentalConstraint"
    (decision,) = events(store, "m42", "RecoveryDecided")
    assert (decision.strategy, decision.rule) == ("ChangeForEquivalentTask", "Table2Rule7")
    assert "warehouse_1" in decision.details["unreachable"]
    assert decision.details["chosen"] == "workstation_2"
    (order,) = events(store, "m42", "OrderAdded")
    assert order.order["priority"] == "HighPriority" and order.order["component_type"] == "cylinder"
    assert plans(store, "m42")[-1] == FIG_16
    adapted = events(store, "m42", "PlanAdapted")
    assert [a.failure_id for a in adapted] == ["m42-f1", ""]  # the failure, then the new order
    assert result.outcome == "completed"
    assert result.delivered == ("order_1", "order_2")


@pytest.mark.slow
@pytest.mark.parametrize("make", [case_4_1, case_4_2], ids=["4.1", "4.2"])
def test_each_case_run_twice_gives_the_same_log(tmp_path, make):
    digests = []
    for name in ("first", "second"):
        with store_at(tmp_path, name) as store:
            run(make("m"), store)
            digests.append(log_digest(store))
    assert digests[0] == digests[1]
