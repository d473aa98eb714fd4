"""The projection's history vocabulary is declared in the ontology (ontology/history-vocabulary.ttl)."""

from __future__ import annotations

import rdflib

from orchestrator import events
from orchestrator.events import registered_event_types
from orchestrator.knowledge.history import event_triples
from orchestrator.knowledge.namespaces import AMR, RDF
from orchestrator.knowledge.ontology import read_graph
from tests.knowledge.histories import append_case_41


def test_every_event_type_of_the_catalogue_is_an_ontology_class():
    graph = read_graph()
    classes = set(graph.subjects(rdflib.RDF.type, rdflib.OWL.Class))
    # Only the catalogue's own types: other tests register throwaway ones.
    catalogue = [
        name
        for name in registered_event_types()
        if getattr(getattr(events, name, None), "__module__", None) == events.__name__
    ]
    assert len(catalogue) >= 27
    missing = [name for name in catalogue if rdflib.URIRef(AMR + name) not in classes]
    assert missing == []


def test_every_amr_term_the_projection_writes_for_case_41_is_declared(store):
    append_case_41(store)
    declared = {str(s) for s in read_graph().subjects(rdflib.RDF.type, None)}
    used: set[str] = set()
    for recorded in store.read_all(1, decode=True):
        for quad in event_triples(recorded):
            used.add(quad.predicate.value)
            if quad.predicate.value == RDF + "type":
                used.add(quad.object.value)
    undeclared = sorted(iri for iri in used if iri.startswith(AMR) and iri not in declared)
    assert undeclared == []
