"""Failure diagnosis: a detected failure classified in the ontology, with its Table 1 context.

`diagnose` is a pure function: the failure kind's place in the Fig. 8 taxonomy and
its default narrative come from the ontology (`knowledge.ontology`); the context
(task priority, time constraint, resource availability) from the order and from
whether an equivalent component exists. It does not choose the strategy.
"""

from __future__ import annotations

from dataclasses import dataclass

from orchestrator.events import FailureDetected, FailureDiagnosed
from orchestrator.knowledge.ontology import default_narrative, failure_kinds, failure_taxonomy

UNCLASSIFIED = "UnclassifiedFailure"
EQUIVALENT_TASK_EXISTS = "EquivalentTaskExists"
ENVIRONMENTAL_CONSTRAINT = "EnvironmentalConstraint"
LACK_OF_RESOURCES = "LackOfResources"
INCOMPLETE_DIAGNOSIS = "IncompleteDiagnosis"
IRRELEVANT_FAILURE = "IrrelevantFailure"
#: Narratives of the robot itself: they matter whatever the task served.
ROBOT_NARRATIVES = frozenset(
    {"CriticalSystemError", "MechanicalErrorNarrative", "SoftwareErrorNarrative", "BatteryDepleted"}
)
RESOURCES_AVAILABLE = "ResourcesAvailable"
RESOURCES_NOT_AVAILABLE = "ResourcesNotAvailable"

#: Narratives whose recovery needs the same component fetched elsewhere.
NEEDS_EQUIVALENT = frozenset({EQUIVALENT_TASK_EXISTS, ENVIRONMENTAL_CONSTRAINT})


@dataclass(frozen=True, slots=True)
class TaskContext:
    """Table 1's columns for the failed task (values are the ontology's local names)."""

    priority: str = "LowPriority"
    time_constraint: str = "FlexibleSchedule"


def diagnose(
    failure: FailureDetected,
    context: TaskContext,
    *,
    equivalent_available: bool | None,
    irrelevant: bool = False,
) -> FailureDiagnosed:
    """Classify `failure` (fro:TaskFailure) and name its narrative and Table 1 context.

    `equivalent_available` says whether the same kind of component can be had
    elsewhere (None: the question does not apply to this failure). A narrative that
    needs an equivalent task becomes LackOfResources when none exists. `irrelevant`: the
    failed task serves no order any more (its order was withdrawn), so the failure is an
    IrrelevantFailure (Table 2, rule 4) unless it is the robot's own (system, battery).
    """
    kind = failure.failure_kind if failure.failure_kind in failure_kinds() else UNCLASSIFIED
    narrative = default_narrative(kind)
    if irrelevant and narrative not in ROBOT_NARRATIVES:
        narrative = IRRELEVANT_FAILURE
    elif narrative in NEEDS_EQUIVALENT and equivalent_available is False:
        narrative = LACK_OF_RESOURCES
    resources = RESOURCES_NOT_AVAILABLE if equivalent_available is False else RESOURCES_AVAILABLE
    return FailureDiagnosed(
        mission_id=failure.mission_id,
        failure_id=failure.failure_id,
        failure_class=kind,
        taxonomy=failure_taxonomy(kind),
        narrative=narrative,
        priority=context.priority,
        time_constraint=context.time_constraint,
        resources=resources,
    )
