"""Diagnosis and equivalent-task search on the lab world."""

from __future__ import annotations

from orchestrator.events import FailureDetected
from orchestrator.knowledge.rules import RecoveryRules
from orchestrator.knowledge.world import WorldModel
from orchestrator.recovery.diagnosis import TaskContext, diagnose
from orchestrator.recovery.equivalent import find_equivalent

CONTEXT = TaskContext("HighPriority", "TightSchedule")


def _failure(kind):
    return FailureDetected(
        "m1",
        "m1-f1",
        "monitor",
        ("wait_until_loading", "warehouse_1", "box_1", "idmind"),
        "box_1 not at warehouse_1",
        kind,
    )


def test_object_not_found_is_inaccurate_inventory_with_an_equivalent_task():
    diagnosis = diagnose(_failure("ObjectNotFound"), CONTEXT, equivalent_available=True)
    assert diagnosis.failure_class == "ObjectNotFound"
    assert diagnosis.taxonomy[:2] == ("ObjectNotFound", "InaccurateInventory")
    assert diagnosis.taxonomy[-1] == "TaskFailure"
    assert diagnosis.narrative == "EquivalentTaskExists"
    assert diagnosis.resources == "ResourcesAvailable"
    decision = RecoveryRules.load().select(
        diagnosis.narrative, diagnosis.priority, diagnosis.time_constraint, diagnosis.resources
    )
    assert (decision.strategy, decision.rule_id) == ("ChangeForEquivalentTask", "Table2Rule2")


def test_without_an_equivalent_the_narrative_is_lack_of_resources_and_help_is_called():
    diagnosis = diagnose(_failure("ObjectNotFound"), CONTEXT, equivalent_available=False)
    assert (diagnosis.narrative, diagnosis.resources) == ("LackOfResources", "ResourcesNotAvailable")
    decision = RecoveryRules.load().select(
        diagnosis.narrative, diagnosis.priority, diagnosis.time_constraint, diagnosis.resources
    )
    assert decision.strategy == "CallHelp"


def test_path_planning_problem_is_an_environmental_constraint():
    diagnosis = diagnose(_failure("PathPlanningProblem"), CONTEXT, equivalent_available=True)
    assert diagnosis.taxonomy[:2] == ("PathPlanningProblem", "RobotNavigationFailures")
    assert diagnosis.narrative == "EnvironmentalConstraint"


def test_unknown_kind_is_an_incomplete_diagnosis():
    diagnosis = diagnose(_failure("Gremlins"), CONTEXT, equivalent_available=None)
    assert diagnosis.failure_class == "UnclassifiedFailure"
    assert diagnosis.narrative == "IncompleteDiagnosis"


def test_equivalent_task_in_the_lab_is_table_3_and_workstation_2():
    world = WorldModel.lab()
    found = find_equivalent(world, "box", 1, (0.0, 0.0), not_found_at="dock", ordering_location="workstation_1")
    assert found.counts == {"workstation_1": 5, "workstation_2": 15, "workstation_3": 10}
    assert found.minima == {"workstation_1": 20, "workstation_2": 10, "workstation_3": 5}
    assert found.location == "workstation_2"
    assert found.component == "box_ws2_01"
    details = found.as_dict()
    assert details["chosen"] == "workstation_2"
    distances = {c["location"]: c["distance"] for c in details["candidates"]}
    assert distances["workstation_2"] == 5.0 and distances["workstation_3"] > 12


def test_unavailable_location_is_excluded_with_its_reason():
    world = WorldModel.lab()
    found = find_equivalent(
        world,
        "box",
        1,
        (0.0, 0.0),
        not_found_at="dock",
        ordering_location="workstation_1",
        unavailable={"workstation_2": "cut off by a closed corridor"},
    )
    assert found.location == "workstation_3"
    reasons = {c.location: c.excluded for c in found.choice.candidates}
    assert "closed corridor" in reasons["workstation_2"]


def test_a_failure_of_a_task_that_serves_no_order_is_irrelevant_unless_it_is_the_robots_own():
    for kind in ("NetworkOutage", "ObjectNotFound", "PathPlanningProblem"):
        diagnosis = diagnose(_failure(kind), TaskContext(), equivalent_available=None, irrelevant=True)
        assert diagnosis.narrative == "IrrelevantFailure", kind
    for kind, narrative in (("SoftwareError", "SoftwareErrorNarrative"), ("LowBattery", "BatteryDepleted")):
        diagnosis = diagnose(_failure(kind), TaskContext(), equivalent_available=None, irrelevant=True)
        assert diagnosis.narrative == narrative, kind
