"""Event -> history triples: ontology terms, links to event position and sim time."""

from __future__ import annotations

import re
from dataclasses import dataclass

from pyoxigraph import Store

from orchestrator import events as ev
from orchestrator.knowledge.history import event_triples, is_mapped
from orchestrator.knowledge.namespaces import HIST, PREFIXES
from orchestrator.store import RecordedEvent


def _recorded(
    event: ev.Event, position: int = 42, sim_time: float | None = 5.0, stream: str = "mission-m1"
) -> RecordedEvent:
    return RecordedEvent(position, stream, 1, type(event).event_type, 1, {}, {}, sim_time, 0.0, event)


def _ask(quads, query: str) -> bool:
    """ASK over the quads; `hist:a/b` is spelled out (a slash is not allowed in a prefixed name)."""
    store = Store()
    store.extend(quads)
    query = re.sub(r"hist:([\w/.-]+\w)", lambda m: f"<{HIST}{m.group(1)}>", query)
    return bool(store.query("ASK { " + query + " }", prefixes=PREFIXES))


def test_failure_is_typed_by_the_taxonomy_and_linked_to_its_event() -> None:
    quads = event_triples(
        _recorded(
            ev.FailureDetected("m1", "f1", "plan_monitor", ("move_base", "idmind"), "box missing", "ObjectNotFound")
        )
    )
    assert _ask(
        quads,
        """hist:failure/m1/f1 a fro:TaskFailure, amr:ObjectNotFound ;
        amr:fromEvent hist:event/42 ; amr:position 42 ; amr:simTime 5.0e0 ; amr:ofMission hist:mission/m1 ;
        fro:hasSymptom [ a fro:FailureSymptom ; rdfs:label "box missing" ] .
        hist:event/42 a amr:FailureDetected ; amr:position 42 .""",
    )


def test_diagnosis_adds_taxonomy_classes_narrative_and_context() -> None:
    quads = event_triples(
        _recorded(
            ev.FailureDiagnosed(
                "m1",
                "f1",
                "ObjectNotFound",
                ("InaccurateInventory",),
                "lack of resources",
                "High",
                "Tight",
                "Available",
            )
        )
    )
    assert _ask(
        quads,
        """hist:failure/m1/f1 a amr:ObjectNotFound, amr:InaccurateInventory ;
        fro:hasDiagnosis ?d ; fro:hasNarrative ?n .
        ?d a fro:FailureDiagnosis ; fro:concludesNarrative ?n ; amr:hasTaskPriority amr:HighPriority ;
           amr:hasTimeConstraint amr:TightSchedule ; amr:hasResourceAvailability amr:ResourcesAvailable .
        ?n a fro:FailureNarrative ; rdfs:label "lack of resources" .""",
    )


def test_recovery_decision_and_plan_adaptation_use_strategy_and_ocra_terms() -> None:
    decided = event_triples(
        _recorded(ev.RecoveryDecided("m1", "f1", "ChangeForEquivalentTask", "t1-r1", ("RepeatLastAction",)), 43)
    )
    assert _ask(
        decided,
        """?d a amr:RecoveryDecision ; amr:strategy amr:ChangeForEquivalentTask ;
        amr:excludedStrategy amr:RepeatLastAction ; amr:forFailure hist:failure/m1/f1 ; amr:position 43 .""",
    )
    adapted = event_triples(_recorded(ev.PlanAdapted("m1", "p1", "p2", "f1"), 44))
    assert _ask(
        adapted,
        """?a a ocra:PlanAdaptation ; amr:oldPlan hist:plan/m1/p1 ; amr:newPlan hist:plan/m1/p2 .
        hist:plan/m1/p2 ocra:isBetterPlanThan hist:plan/m1/p1 .""",
    )


def test_plan_becomes_a_dul_plan_with_ordered_tasks() -> None:
    quads = event_triples(
        _recorded(ev.PlanProduced("m1", "p1", (("undock", "idmind"), ("dock", "idmind")), 2.0, "fd", "1", 0.1, "h"))
    )
    assert _ask(
        quads,
        """hist:plan/m1/p1 a dul:Plan ; amr:actionCount 2 ; dul:definesTask ?t .
        ?t a dul:Task ; amr:index 1 ; amr:actionName "dock" ; amr:arguments "idmind" .""",
    )


def test_goal_orders_carry_priority_and_time_constraint_statuses() -> None:
    quads = event_triples(
        _recorded(
            ev.GoalAccepted(
                "m1",
                "idmind",
                (
                    {
                        "order_id": "o1",
                        "component_type": "box",
                        "destination": "workstation_1",
                        "quantity": 1,
                        "priority": "high",
                        "time_constraint": "FlexibleSchedule",
                    },
                ),
            )
        )
    )
    assert _ask(
        quads,
        """hist:mission/m1 a amr:Mission ; amr:robot on:idmind ; amr:hasOrder hist:order/o1 .
        hist:order/o1 amr:componentType on:box ; amr:destination on:workstation_1 ;
        amr:hasTaskPriority amr:HighPriority ; amr:hasTimeConstraint amr:FlexibleSchedule .""",
    )


def test_event_without_sim_time_has_no_sim_time_triple() -> None:
    quads = event_triples(_recorded(ev.WorkerStarted("w1"), sim_time=None, stream="system"))
    assert not _ask(quads, "?s amr:simTime ?t")
    assert _ask(quads, 'hist:event/42 a amr:WorkerStarted ; amr:worker "w1"')


@ev.register
@dataclass(frozen=True, slots=True)
class KnowledgeTestUnmapped(ev.Event):
    note: str = ""


def test_unknown_event_types_yield_no_triples() -> None:
    event = KnowledgeTestUnmapped("x")
    assert not is_mapped(event)
    assert event_triples(_recorded(event)) == []
    assert is_mapped(ev.TreeTicked("m1", 1, 0, ()))


def test_every_catalogue_event_type_of_the_skeleton_is_mapped() -> None:
    skeleton = {
        "PolicyConfigured",
        "WorkerStarted",
        "WorkerHeartbeat",
        "WorkerStopped",
        "WorldLoaded",
        "ObservationRecorded",
        "InventoryChanged",
        "RobotStatusChanged",
        "OperatorResponded",
        "GoalAccepted",
        "OrderAdded",
        "PlanProduced",
        "PlanNotFound",
        "PlanningTimedOut",
        "PlannerCrashed",
        "TreeDispatched",
        "TreeTicked",
        "ActionStarted",
        "ActionFinished",
        "FailureDetected",
        "FailureDiagnosed",
        "RecoveryDecided",
        "PlanAdapted",
        "HelpRequested",
        "GlobalRecoveryPerformed",
        "MissionCompleted",
        "MissionAborted",
    }
    from orchestrator.knowledge.history import _MAPPERS

    assert skeleton <= {cls.event_type for cls in _MAPPERS}


def test_ids_and_texts_with_awkward_characters_stay_valid_rdf() -> None:
    quads = event_triples(
        _recorded(ev.FailureDetected("m 1/<x>", 'f"1', "s", ("a b",), 'line\n"quoted" \\ ünï', "Object Not#Found"))
    )
    subjects = {q.subject.value for q in quads}
    assert "https://w3id.org/amrorch/history/failure/m%201/%3Cx%3E/f%221" in subjects
    labels = {q.object.value for q in quads if q.predicate.value.endswith("#label")}
    assert 'line\n"quoted" \\ ünï' in labels


def test_non_finite_sim_time_is_a_valid_double() -> None:
    quads = event_triples(_recorded(ev.WorkerStopped("w1"), sim_time=float("inf"), stream="system"))
    assert any(q.object.value == "INF" for q in quads)
