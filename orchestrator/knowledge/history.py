"""Events as history triples: the pure `event_triples(recorded)` the projection folds.

Every event becomes `hist:event/<position>` (typed `amr:<EventType>`, with its
position and sim time); what it is about (missions, orders, plans and
their tasks, failures typed by the taxonomy, diagnoses, recovery decisions, plan
adaptations, help requests, observations) becomes individuals under `hist:` in
ontology terms, each linked back with `amr:fromEvent`, `amr:position`,
`amr:simTime`. All history lives in the default graph; this module does no I/O
and does not change the current world (that is `world_delta.py`).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

from pyoxigraph import Quad, RdfFormat, parse

from orchestrator import events as ev
from orchestrator.knowledge.namespaces import HIST
from orchestrator.knowledge.ntriples import (
    FROM_EVENT,
    OF_MISSION,
    POSITION,
    RDF_TYPE,
    RDFS_LABEL,
    SIM_TIME,
    SOSA_FEATURE,
    SOSA_OBSERVATION,
    SOSA_RESULT,
    amr,
    double,
    dul,
    fro,
    hist,
    integer,
    ocra,
    on,
    text,
)
from orchestrator.store import RecordedEvent

NamedNode = str  # an IRI in N-Triples syntax, "<...>"


class _Triples:
    """Collects the N-Triples lines of one event; `derive` makes an individual linked to the event."""

    __slots__ = ("event", "lines", "pos", "position", "sim")

    def __init__(self, recorded: RecordedEvent) -> None:
        self.position = recorded.position
        self.event = f"<{HIST}event/{recorded.position}>"
        self.sim = double(recorded.sim_time) if recorded.sim_time is not None else None
        self.pos = integer(recorded.position)
        e = self.event
        self.lines = [f"{e} {RDF_TYPE} {amr(recorded.event_type)} .", f"{e} {POSITION} {self.pos} ."]
        if self.sim is not None:
            self.lines.append(f"{e} {SIM_TIME} {self.sim} .")

    def add(self, subject: str, predicate: str, obj: str | None) -> None:
        if obj is not None:
            self.lines.append(f"{subject} {predicate} {obj} .")

    def derive(self, path: str, *types: str, linked: bool = True) -> str:
        """The individual `hist:<path>` with its types; `linked` adds fromEvent, position, simTime."""
        node = hist(path)
        lines = self.lines
        for t in types:
            lines.append(f"{node} {RDF_TYPE} {t} .")
        if linked:
            lines.append(f"{node} {FROM_EVENT} {self.event} .")
            lines.append(f"{node} {POSITION} {self.pos} .")
            if self.sim is not None:
                lines.append(f"{node} {SIM_TIME} {self.sim} .")
        return node


def _mission(mission_id: str) -> NamedNode:
    return hist(f"mission/{mission_id}")


def _failure(mission_id: str, failure_id: str) -> NamedNode:
    return hist(f"failure/{mission_id}/{failure_id}")


def _plan(mission_id: str, plan_id: str) -> NamedNode:
    return hist(f"plan/{mission_id}/{plan_id}")


def _status(value: Any, suffix: str) -> NamedNode | None:
    """`amr:HighPriority` from "HighPriority", "High" or "high" (suffix "Priority")."""
    if value in (None, ""):
        return None
    name = str(value)
    name = name[0].upper() + name[1:]
    return amr(name if name.endswith(suffix) else name + suffix)


def _resources(value: str) -> NamedNode | None:
    """`amr:ResourcesAvailable` from "Available", "ResourcesAvailable", "NotAvailable", ..."""
    if not value:
        return None
    name = value[0].upper() + value[1:]
    return amr(name if name.startswith("Resources") else "Resources" + name)


def _order(t: _Triples, mission: NamedNode, order: dict[str, Any]) -> None:
    node = t.derive(f"order/{order.get('order_id', t.position)}", amr("Order"))
    t.add(node, OF_MISSION, mission)
    t.add(mission, amr("hasOrder"), node)
    if order.get("component_type"):
        t.add(node, amr("componentType"), on(str(order["component_type"])))
    if order.get("component"):
        t.add(node, amr("component"), on(str(order["component"])))
    if order.get("destination"):
        t.add(node, amr("destination"), on(str(order["destination"])))
    if order.get("quantity") is not None:
        t.add(node, amr("quantity"), integer(order["quantity"]))
    t.add(node, amr("hasTaskPriority"), _status(order.get("priority"), "Priority"))
    t.add(node, amr("hasTimeConstraint"), _status(order.get("time_constraint"), "Schedule"))


def _goal_accepted(t: _Triples, e: ev.GoalAccepted) -> None:
    mission = t.derive(f"mission/{e.mission_id}", amr("Mission"))
    t.add(mission, RDFS_LABEL, text(e.mission_id))
    t.add(mission, amr("robot"), on(e.robot))
    for order in e.orders:
        _order(t, mission, order)


def _order_added(t: _Triples, e: ev.OrderAdded) -> None:
    _order(t, _mission(e.mission_id), e.order)


def _plan_produced(t: _Triples, e: ev.PlanProduced) -> None:
    plan = t.derive(f"plan/{e.mission_id}/{e.plan_id}", dul("Plan"))
    t.add(plan, OF_MISSION, _mission(e.mission_id))
    t.add(plan, RDFS_LABEL, text(e.plan_id))
    t.add(plan, amr("planner"), text(e.planner))
    t.add(plan, amr("plannerVersion"), text(e.planner_version))
    t.add(plan, amr("cost"), double(e.cost))
    t.add(plan, amr("inputHash"), text(e.input_hash))
    t.add(plan, amr("actionCount"), integer(len(e.actions)))
    for index, action in enumerate(e.actions):
        task = t.derive(f"plan/{e.mission_id}/{e.plan_id}/task/{index}", dul("Task"), linked=False)
        t.add(plan, dul("definesTask"), task)
        t.add(task, amr("index"), integer(index))
        t.add(task, amr("actionName"), text(action[0]) if action else None)
        t.add(task, amr("arguments"), text(" ".join(action[1:])))


def _planning_failed(t: _Triples, e: ev.PlanNotFound | ev.PlanningTimedOut | ev.PlannerCrashed) -> None:
    t.add(t.event, OF_MISSION, _mission(e.mission_id))
    t.add(t.event, amr("planner"), text(e.planner))
    t.add(t.event, amr("inputHash"), text(e.input_hash))


def _tree_dispatched(t: _Triples, e: ev.TreeDispatched) -> None:
    execution = t.derive(f"execution/{e.mission_id}/{e.plan_id}/{t.position}", dul("PlanExecution"))
    t.add(execution, dul("satisfies"), _plan(e.mission_id, e.plan_id))
    t.add(execution, OF_MISSION, _mission(e.mission_id))


def _tree_ticked(t: _Triples, e: ev.TreeTicked) -> None:
    t.add(t.event, OF_MISSION, _mission(e.mission_id))
    t.add(t.event, amr("tick"), integer(e.tick))
    if e.idle_ticks:
        t.add(t.event, amr("idleTicks"), integer(e.idle_ticks))


def _action(t: _Triples, e: ev.ActionStarted | ev.ActionFinished) -> None:
    t.add(t.event, OF_MISSION, _mission(e.mission_id))
    t.add(t.event, amr("actionName"), text(e.action))
    t.add(t.event, amr("arguments"), text(" ".join(e.args)))
    if isinstance(e, ev.ActionFinished):
        t.add(t.event, amr("status"), text(e.status))
        if e.failure_kind:
            t.add(t.event, amr("failureKind"), amr(e.failure_kind))


def _failure_detected(t: _Triples, e: ev.FailureDetected) -> None:
    kind = amr(e.failure_kind or "UnclassifiedFailure")
    failure = t.derive(f"failure/{e.mission_id}/{e.failure_id}", fro("TaskFailure"), kind)
    t.add(failure, amr("failureKind"), kind)
    t.add(failure, OF_MISSION, _mission(e.mission_id))
    t.add(failure, RDFS_LABEL, text(e.failure_id))
    t.add(failure, amr("source"), text(e.source))
    t.add(failure, amr("failedTask"), text(" ".join(e.task)))
    symptom = t.derive(f"failure/{e.mission_id}/{e.failure_id}/symptom", fro("FailureSymptom"))
    t.add(failure, fro("hasSymptom"), symptom)
    t.add(symptom, RDFS_LABEL, text(e.symptom))
    if e.detail:
        t.add(failure, amr("detail"), text(e.detail))


def _failure_diagnosed(t: _Triples, e: ev.FailureDiagnosed) -> None:
    failure = _failure(e.mission_id, e.failure_id)
    path = f"diagnosis/{e.mission_id}/{e.failure_id}/{t.position}"
    diagnosis = t.derive(path, fro("FailureDiagnosis"))
    t.add(failure, fro("hasDiagnosis"), diagnosis)
    t.add(diagnosis, OF_MISSION, _mission(e.mission_id))
    for cls in dict.fromkeys((e.failure_class, *e.taxonomy)):
        t.add(failure, RDF_TYPE, amr(cls))
    t.add(diagnosis, amr("failureClass"), amr(e.failure_class))
    narrative = t.derive(path + "/narrative", fro("FailureNarrative"))
    t.add(diagnosis, fro("concludesNarrative"), narrative)
    t.add(failure, fro("hasNarrative"), narrative)
    t.add(narrative, RDFS_LABEL, text(e.narrative))
    t.add(diagnosis, amr("hasTaskPriority"), _status(e.priority, "Priority"))
    t.add(diagnosis, amr("hasTimeConstraint"), _status(e.time_constraint, "Schedule"))
    t.add(diagnosis, amr("hasResourceAvailability"), _resources(e.resources))


def _recovery_decided(t: _Triples, e: ev.RecoveryDecided) -> None:
    decision = t.derive(f"decision/{e.mission_id}/{e.failure_id}/{t.position}", amr("RecoveryDecision"))
    t.add(decision, amr("forFailure"), _failure(e.mission_id, e.failure_id))
    t.add(decision, OF_MISSION, _mission(e.mission_id))
    t.add(decision, amr("strategy"), amr(e.strategy))
    t.add(decision, amr("rule"), text(e.rule))
    for excluded in e.excluded_strategies:
        t.add(decision, amr("excludedStrategy"), amr(excluded))
    if e.details:
        t.add(decision, amr("details"), text(json.dumps(e.details, sort_keys=True)))


def _plan_adapted(t: _Triples, e: ev.PlanAdapted) -> None:
    adaptation = t.derive(f"adaptation/{e.mission_id}/{t.position}", ocra("PlanAdaptation"))
    old, new = _plan(e.mission_id, e.old_plan_id), _plan(e.mission_id, e.new_plan_id)
    t.add(adaptation, OF_MISSION, _mission(e.mission_id))
    t.add(adaptation, amr("forFailure"), _failure(e.mission_id, e.failure_id))
    t.add(adaptation, amr("oldPlan"), old)
    t.add(adaptation, amr("newPlan"), new)
    t.add(new, ocra("isBetterPlanThan"), old)
    t.add(old, ocra("isWorsePlanThan"), new)
    if e.reason:
        t.add(adaptation, amr("reason"), text(e.reason))


def _help_requested(t: _Triples, e: ev.HelpRequested) -> None:
    request = t.derive(f"help/{e.request_id}", amr("HelpRequest"))
    t.add(request, OF_MISSION, _mission(e.mission_id))
    t.add(request, amr("reason"), text(e.reason))


def _operator_responded(t: _Triples, e: ev.OperatorResponded) -> None:
    t.add(t.event, amr("respondsTo"), hist(f"help/{e.request_id}"))
    t.add(t.event, amr("operatorAction"), text(e.action))
    t.add(t.event, amr("operator"), text(e.operator))
    if e.quantity is not None:
        t.add(t.event, amr("quantity"), integer(e.quantity))
    if e.destination:
        t.add(t.event, amr("destination"), on(e.destination))


def _global_recovery(t: _Triples, e: ev.GlobalRecoveryPerformed) -> None:
    t.add(t.event, OF_MISSION, _mission(e.mission_id))
    t.add(t.event, amr("robot"), on(e.robot))
    t.add(t.event, amr("actionName"), text(e.action))
    t.add(t.event, amr("attempt"), integer(e.attempt))
    t.add(t.event, amr("status"), text(e.status))


def _mission_completed(t: _Triples, e: ev.MissionCompleted) -> None:
    mission = _mission(e.mission_id)
    t.add(t.event, OF_MISSION, mission)
    t.add(mission, amr("outcome"), amr("MissionCompleted"))
    t.add(mission, amr("endedBy"), t.event)
    for item in e.delivered:
        t.add(mission, amr("delivered"), on(item))


def _mission_aborted(t: _Triples, e: ev.MissionAborted) -> None:
    mission = _mission(e.mission_id)
    t.add(t.event, OF_MISSION, mission)
    t.add(mission, amr("outcome"), amr("MissionAborted"))
    t.add(mission, amr("endedBy"), t.event)
    t.add(t.event, amr("reason"), text(e.reason))


def _mission_halted(t: _Triples, e: ev.MissionHalted) -> None:
    t.add(t.event, OF_MISSION, _mission(e.mission_id))
    t.add(t.event, amr("worker"), text(e.worker_id))
    t.add(t.event, amr("reason"), text(e.reason))


def _world_loaded(t: _Triples, e: ev.WorldLoaded) -> None:
    t.add(t.event, amr("worldName"), text(e.name))
    t.add(t.event, amr("digest"), text(e.digest))


def _inventory_changed(t: _Triples, e: ev.InventoryChanged) -> None:
    t.add(t.event, amr("component"), on(e.component))
    t.add(t.event, amr("componentType"), on(e.component_type))
    t.add(t.event, amr("toLocation"), on(e.location) if e.location else None)
    t.add(t.event, amr("fromLocation"), on(e.previous_location) if e.previous_location else None)


def _observation(t: _Triples, e: ev.ObservationRecorded) -> None:
    observation = t.derive(f"observation/{t.position}", SOSA_OBSERVATION)
    t.add(observation, amr("source"), text(e.source))
    t.add(observation, amr("observationKind"), text(e.kind))
    t.add(observation, SOSA_RESULT, text(json.dumps(e.data, sort_keys=True)))
    for key in ("robot", "component"):
        if isinstance(e.data.get(key), str):
            t.add(observation, SOSA_FEATURE, on(e.data[key]))
    if isinstance(e.data.get("location"), str):
        t.add(observation, amr("atLocation"), on(e.data["location"]))


def _robot_status(t: _Triples, e: ev.RobotStatusChanged) -> None:
    t.add(t.event, amr("robot"), on(e.robot))
    t.add(t.event, amr("hasAgentStatus"), amr(e.status))
    if e.reason:
        t.add(t.event, amr("reason"), text(e.reason))


def _components_reserved(t: _Triples, e: ev.ComponentsReserved) -> None:
    for component in e.components:
        t.add(t.event, amr("component"), on(component))


def _policy(t: _Triples, e: ev.PolicyConfigured) -> None:
    t.add(t.event, RDFS_LABEL, text(e.name))
    t.add(t.event, amr("planningAttempts"), integer(e.planning_attempts))
    t.add(t.event, amr("replanningAttempts"), integer(e.replanning_attempts))
    t.add(t.event, amr("globalRecoveryAttempts"), integer(e.global_recovery_attempts))


def _worker(t: _Triples, e: ev.WorkerStarted | ev.WorkerHeartbeat | ev.WorkerStopped | ev.LeaseTaken) -> None:
    t.add(t.event, amr("worker"), text(e.worker_id))


_MAPPERS: dict[type[ev.Event], Callable[[_Triples, Any], None]] = {
    ev.GoalAccepted: _goal_accepted,
    ev.OrderAdded: _order_added,
    ev.PlanProduced: _plan_produced,
    ev.PlanNotFound: _planning_failed,
    ev.PlanningTimedOut: _planning_failed,
    ev.PlannerCrashed: _planning_failed,
    ev.TreeDispatched: _tree_dispatched,
    ev.TreeTicked: _tree_ticked,
    ev.ActionStarted: _action,
    ev.ActionFinished: _action,
    ev.FailureDetected: _failure_detected,
    ev.FailureDiagnosed: _failure_diagnosed,
    ev.RecoveryDecided: _recovery_decided,
    ev.PlanAdapted: _plan_adapted,
    ev.HelpRequested: _help_requested,
    ev.OperatorResponded: _operator_responded,
    ev.GlobalRecoveryPerformed: _global_recovery,
    ev.MissionCompleted: _mission_completed,
    ev.MissionAborted: _mission_aborted,
    ev.MissionHalted: _mission_halted,
    ev.WorldLoaded: _world_loaded,
    ev.InventoryChanged: _inventory_changed,
    ev.ObservationRecorded: _observation,
    ev.RobotStatusChanged: _robot_status,
    ev.ComponentsReserved: _components_reserved,
    ev.PolicyConfigured: _policy,
    ev.WorkerStarted: _worker,
    ev.WorkerHeartbeat: _worker,
    ev.WorkerStopped: _worker,
    ev.LeaseTaken: _worker,
}


def is_mapped(event: ev.Event | None) -> bool:
    """Whether `event_triples` knows this event's type (unknown types are skipped)."""
    return event is not None and type(event) in _MAPPERS


def event_lines(recorded: RecordedEvent) -> list[str]:
    """The history of one recorded event as N-Triples lines; [] for a type this mapping does not know."""
    mapper = _MAPPERS.get(type(recorded.event))
    if mapper is None:
        return []
    t = _Triples(recorded)
    mapper(t, recorded.event)
    return t.lines


def event_triples(recorded: RecordedEvent) -> list[Quad]:
    """The history quads (default graph) of one recorded event; [] for an unknown type."""
    lines = event_lines(recorded)
    return list(parse("\n".join(lines), RdfFormat.N_QUADS)) if lines else []
