"""The shipped ontology files: MIREOT provenance, labels, taxonomy, parse errors."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
import rdflib
from rdflib.namespace import OWL, RDF, RDFS

from orchestrator.errors import OntologyError
from orchestrator.knowledge.namespaces import AMR, CORA, DUL, FRO, OCRA, ON, SSN
from orchestrator.knowledge.ontology import (
    default_narrative,
    failure_kinds,
    failure_taxonomy,
    load_ontology,
    ontology_files,
    read_graph,
    term_iri,
)
from orchestrator.resources import data_path

SOSA = "http://www.w3.org/ns/sosa/"
# Borrowed namespace -> the source ontology its terms must be rdfs:isDefinedBy.
SOURCES = {
    DUL: "http://www.ontologydesignpatterns.org/ont/dul/DUL.owl",
    CORA: "http://purl.org/ieee1872-owl/cora-bare",
    SSN: SSN,
    SOSA: SOSA,
    OCRA: "http://www.iri.upc.edu/groups/perception/OCRA/ont/ocra.owl",
    FRO: "https://w3id.org/amrorch/failrecont",
}
OWN = (AMR, ON)


@pytest.fixture(scope="module")
def graph() -> rdflib.Graph:
    return read_graph()


def _declared(graph: rdflib.Graph) -> set[rdflib.URIRef]:
    kinds = (OWL.Class, OWL.ObjectProperty, OWL.DatatypeProperty)
    return {s for k in kinds for s in graph.subjects(RDF.type, k) if isinstance(s, rdflib.URIRef)}


def test_every_declared_term_is_in_a_known_namespace(graph):
    stray = sorted(str(t) for t in _declared(graph) if not str(t).startswith((*SOURCES, *OWN)))
    assert stray == []


def test_every_borrowed_term_is_defined_by_its_real_source(graph):
    for term in _declared(graph):
        namespace = next((ns for ns in SOURCES if str(term).startswith(ns)), None)
        if namespace is None:
            continue
        defined_by = {str(o) for o in graph.objects(term, RDFS.isDefinedBy)}
        assert defined_by == {SOURCES[namespace]}, term


def test_every_class_and_property_has_a_label_and_a_definition(graph):
    for cls in _declared(graph):
        if isinstance(cls, rdflib.URIRef):
            assert list(graph.objects(cls, RDFS.label)), f"{cls} has no rdfs:label"
            assert list(graph.objects(cls, RDFS.comment)), f"{cls} has no rdfs:comment"


def test_the_fixed_names_other_areas_rely_on_are_declared(graph):
    classes = set(graph.subjects(RDF.type, OWL.Class))
    amr_classes = [
        "RobotNavigationFailures",
        "CollisionWithMovableObject",
        "LocalizationFailures",
        "CollisionWithFixedObject",
        "PathPlanningProblem",
        "InaccurateInventory",
        "ObjectNotFound",
        "Stockouts",
        "SchedulingFailures",
        "PerceptionFailures",
        "HumanRobotInteractionFailures",
        "MechanicalError",
        "SoftwareError",
        "RecoveryStrategy",
        "PlanStatus",
        "AgentStatus",
        "CandidateForMission",
        "NonCandidateForMission",
        "TaskStatus",
        "TaskState",
        "AtPoseState",
        "CollisionState",
        "PerceptionState",
        "GenericStatus",
        "Priority",
        "HighPriority",
        "LowPriority",
        "TimeConstraint",
        "TightSchedule",
        "FlexibleSchedule",
        "ResourcesAvailability",
        "ResourcesAvailable",
        "ResourcesNotAvailable",
        "HumanAgent",
        "HumanGroup",
        "RecoveryRule",
    ]
    for name in amr_classes:
        assert rdflib.URIRef(AMR + name) in classes, name
    for name in ("TaskFailure", "FailureSymptom", "FailureNarrative", "FailureDiagnosis"):
        assert rdflib.URIRef(FRO + name) in classes, name
    for iri in (CORA + "RobotGroup", DUL + "Situation", DUL + "PlanExecution", OCRA + "PlanAdaptation"):
        assert rdflib.URIRef(iri) in classes, iri
    for iri in (OCRA + "isBetterPlanThan", FRO + "hasNarrative", AMR + "interactsWith", ON + "hasLocation"):
        assert (rdflib.URIRef(iri), RDF.type, OWL.ObjectProperty) in graph, iri
    assert (rdflib.URIRef(OCRA + "isBetterPlanThan"), OWL.inverseOf, rdflib.URIRef(OCRA + "isWorsePlanThan")) in graph


def test_recovery_strategy_is_a_dul_task_and_diagnosis_statuses_are_dul_diagnoses(graph):
    assert (rdflib.URIRef(AMR + "RecoveryStrategy"), RDFS.subClassOf, rdflib.URIRef(DUL + "Task")) in graph
    for status in ("PlanStatus", "AgentStatus", "Priority", "TimeConstraint", "ResourcesAvailability"):
        assert (rdflib.URIRef(AMR + status), RDFS.subClassOf, rdflib.URIRef(DUL + "Diagnosis")) in graph
    strategies = {str(s)[len(AMR) :] for s in graph.subjects(RDF.type, rdflib.URIRef(AMR + "RecoveryStrategy"))}
    assert strategies == {
        "RepeatLastAction",
        "ChangeForEquivalentTask",
        "RemoveFailureTask",
        "IgnoreFailure",
        "CallHelp",
        "RechargeAtDock",  # amrorch's, for LowBattery (issue 13)
    }


def test_the_eleven_narratives_of_table_2_and_amrorchs_battery_one_are_individuals(graph):
    narratives = {str(s)[len(AMR) :] for s in graph.subjects(RDF.type, rdflib.URIRef(FRO + "FailureNarrative"))}
    assert narratives == {
        "IncompleteDiagnosis",
        "EquivalentTaskExists",
        "RemovableTask",
        "IrrelevantFailure",
        "AllStrategiesTried",
        "LackOfResources",
        "EnvironmentalConstraint",
        "TemporaryIssue",
        "CriticalSystemError",
        "MechanicalErrorNarrative",
        "SoftwareErrorNarrative",
        "BatteryDepleted",
    }


def test_the_paper_misspelt_minimum_property_is_equivalent_to_the_correct_one(graph):
    misspelt = rdflib.URIRef(ON + "MinimumNumberComponets")
    assert (misspelt, OWL.equivalentProperty, rdflib.URIRef(AMR + "minimumNumberComponents")) in graph


def test_failure_taxonomy_walks_up_to_task_failure():
    assert failure_taxonomy("ObjectNotFound") == ("ObjectNotFound", "InaccurateInventory", "TaskFailure")
    assert failure_taxonomy("amr:PathPlanningProblem") == (
        "PathPlanningProblem",
        "RobotNavigationFailures",
        "TaskFailure",
    )
    assert failure_taxonomy(FRO + "TaskFailure") == ("TaskFailure",)
    assert {"MechanicalError", "SoftwareError", "Stockouts", "NetworkOutage"} <= set(failure_kinds())


def test_default_narratives_come_from_the_ontology_and_are_inherited():
    assert default_narrative("ObjectNotFound") == "EquivalentTaskExists"
    assert default_narrative("PathPlanningProblem") == "EnvironmentalConstraint"
    assert default_narrative("NetworkOutage") == "TemporaryIssue"
    assert default_narrative("MechanicalError") == "MechanicalErrorNarrative"
    assert default_narrative("SoftwareError") == "SoftwareErrorNarrative"
    assert default_narrative("TaskFailure") == "IncompleteDiagnosis"


def test_a_kind_without_its_own_default_inherits_the_nearest_one(tmp_path: Path):
    copy = tmp_path / "onto"
    shutil.copytree(data_path("ontology"), copy)
    (copy / "extra.ttl").write_text(
        "@prefix amr: <https://w3id.org/amrorch/ontology#> .\n"
        "@prefix owl: <http://www.w3.org/2002/07/owl#> .\n"
        "@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .\n"
        "amr:ShelfEmpty a owl:Class ; rdfs:subClassOf amr:Stockouts .\n"
    )
    assert default_narrative("ShelfEmpty", [copy]) == "LackOfResources"
    assert failure_taxonomy("ShelfEmpty", [copy])[:2] == ("ShelfEmpty", "Stockouts")
    # Answers are kept per file set: an edited file is read again.
    (copy / "extra.ttl").write_text(
        "@prefix amr: <https://w3id.org/amrorch/ontology#> .\n"
        "@prefix owl: <http://www.w3.org/2002/07/owl#> .\n"
        "@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .\n"
        "amr:ShelfEmpty a owl:Class ; rdfs:subClassOf amr:NetworkOutage .\n"
    )
    assert default_narrative("ShelfEmpty", [copy]) == "TemporaryIssue"
    assert failure_taxonomy("ShelfEmpty", [copy])[:2] == ("ShelfEmpty", "NetworkOutage")


def test_an_unknown_failure_kind_is_an_error_listing_the_known_ones():
    with pytest.raises(OntologyError, match="unknown failure kind 'Gremlins'.*ObjectNotFound"):
        failure_taxonomy("Gremlins")


def test_a_turtle_file_that_does_not_parse_names_file_and_line(tmp_path: Path):
    bad = tmp_path / "broken.ttl"
    bad.write_text("@prefix amr: <https://w3id.org/amrorch/ontology#> .\n\namr:A amr:b amr:c .\namr:D amr:e\n")
    with pytest.raises(OntologyError, match=rf"{bad}:4: Turtle syntax error"):
        load_ontology([bad])


def test_an_rdfxml_file_that_does_not_parse_names_file_and_line(tmp_path: Path):
    bad = tmp_path / "broken.owl"
    bad.write_text(
        '<?xml version="1.0"?>\n<rdf:RDF xmlns:rdf="http://www.w3.org/1999/02/22-rdf-syntax-ns#">\n'
        '<rdf:Description rdf:about="http://x#a">\n</rdf:RDF>\n'
    )
    with pytest.raises(OntologyError, match=rf"{bad}:4: RDF/XML syntax error"):
        read_graph([bad])


def test_a_missing_ontology_file_is_named(tmp_path: Path):
    with pytest.raises(OntologyError, match="nope.ttl: no such ontology file"):
        ontology_files([tmp_path / "nope.ttl"])


def test_load_ontology_gives_a_fresh_owlready2_world_each_time():
    first, second = load_ontology(), load_ontology()
    assert first is not second
    robot_group = first[CORA + "RobotGroup"]
    assert robot_group is not None and robot_group.label == ["Robot group"]
    assert first[AMR + "ObjectNotFound"].is_a == [first[AMR + "InaccurateInventory"]]


def test_term_iri_resolves_local_names_to_their_declared_namespace():
    assert term_iri("TaskFailure") == FRO + "TaskFailure"
    assert term_iri("ObjectNotFound") == AMR + "ObjectNotFound"
    assert term_iri("RobotGroup") == CORA + "RobotGroup"
    assert term_iri("CallHelp") == AMR + "CallHelp"
    with pytest.raises(OntologyError, match="term 'Gremlins' is not declared"):
        term_iri("Gremlins")


def test_a_kind_with_two_parents_has_a_deterministic_taxonomy_nearest_first(tmp_path: Path):
    copy = tmp_path / "onto"
    shutil.copytree(data_path("ontology"), copy)
    (copy / "extra.ttl").write_text(
        "@prefix amr: <https://w3id.org/amrorch/ontology#> .\n"
        "@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .\n"
        "amr:Jam rdfs:subClassOf amr:PathPlanningProblem, amr:NetworkOutage .\n"
    )
    assert failure_taxonomy("Jam", [copy]) == (
        "Jam",
        "NetworkOutage",
        "PathPlanningProblem",
        "RobotNavigationFailures",
        "SystemFailures",
        "TaskFailure",
    )
    assert default_narrative("Jam", [copy]) == "TemporaryIssue"
