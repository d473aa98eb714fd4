"""Check the ontology with HermiT (through owlready2): consistency and unsatisfiable classes.

HermiT only says "inconsistent"; to name the offending classes this module runs it
a second time on the TBox plus one probe class per individual (its asserted types
and property values as restrictions), so the individuals whose descriptions cannot
hold show up as unsatisfiable probes. It is not a general explanation engine.
"""

from __future__ import annotations

import io
from dataclasses import dataclass

import owlready2
import rdflib
from rdflib.namespace import OWL, RDF, RDFS, XSD

from orchestrator.errors import OntologyError
from orchestrator.knowledge.namespaces import PREFIXES
from orchestrator.knowledge.ontology import PathsArg, load_ontology, ontology_files, read_graph

_PROBE_NS = "https://w3id.org/amrorch/explain#"
_BUILTIN = (str(OWL), str(RDF), str(RDFS), str(XSD))
_ALL_PREFIXES = {**PREFIXES, "sosa": "http://www.w3.org/ns/sosa/"}


@dataclass(frozen=True, slots=True)
class ConsistencyReport:
    """HermiT's verdict on a set of ontology files."""

    files: tuple[str, ...]
    consistent: bool
    unsatisfiable: tuple[str, ...]
    inconsistent_explanation: tuple[str, ...] = ()

    @property
    def ok(self) -> bool:
        """Consistent and without unsatisfiable classes."""
        return self.consistent and not self.unsatisfiable

    def lines(self) -> list[str]:
        """The report as printable lines (what `amrorch ontology check` prints)."""
        out = [f"files: {len(self.files)}", f"consistent: {'yes' if self.consistent else 'NO'}"]
        out.append(f"unsatisfiable classes: {', '.join(self.unsatisfiable) or 'none'}")
        out.extend(f"  {line}" for line in self.inconsistent_explanation)
        return out


def short_name(iri: str) -> str:
    """`amr:ObjectNotFound` for a known namespace, else the IRI in angle brackets."""
    for prefix, namespace in sorted(_ALL_PREFIXES.items(), key=lambda kv: -len(kv[1])):
        if iri.startswith(namespace):
            return f"{prefix}:{iri[len(namespace) :]}"
    return f"<{iri}>"


def _run_hermit(world: owlready2.World) -> tuple[bool, tuple[str, ...]]:
    """(consistent, unsatisfiable class names) for everything in `world`."""
    try:
        owlready2.sync_reasoner_hermit(world, infer_property_values=False, debug=0)
    except owlready2.OwlReadyInconsistentOntologyError:
        return False, ()
    except owlready2.OwlReadyJavaError as exc:
        raise OntologyError(f"HermiT failed: {exc}") from exc
    unsat = sorted(
        short_name(c.iri)
        for c in world.inconsistent_classes()
        if c is not owlready2.Nothing and not c.iri.startswith(_PROBE_NS)
    )
    return True, tuple(unsat)


def check_consistency(paths: PathsArg = None) -> ConsistencyReport:
    """Run HermiT over the ontology files (default: the shipped ones) in a fresh World."""
    files = tuple(str(p) for p in ontology_files(paths))
    consistent, unsat = _run_hermit(load_ontology(paths))
    if consistent:
        return ConsistencyReport(files, True, unsat)
    unsat, explanation = _explain_inconsistency(read_graph(paths))
    return ConsistencyReport(files, False, unsat, explanation)


# -- naming the culprits of an inconsistency ---------------------------------------------


def _probe_graph(graph: rdflib.Graph) -> tuple[rdflib.Graph, dict[rdflib.URIRef, rdflib.URIRef]]:
    """The TBox of `graph` plus one probe class per named individual; probe -> individual."""
    object_props = set(graph.subjects(RDF.type, OWL.ObjectProperty))
    data_props = set(graph.subjects(RDF.type, OWL.DatatypeProperty))
    individuals = sorted(
        {
            s
            for s, o in graph.subject_objects(RDF.type)
            if isinstance(s, rdflib.URIRef)
            and isinstance(o, rdflib.URIRef)
            and (o == OWL.NamedIndividual or not str(o).startswith(_BUILTIN))
        }
        - set(graph.subjects(RDF.type, OWL.Class))
    )
    members = set(individuals)
    # owlready2 rebases IRIs when a file declares another ontology IRI than the one
    # it is loaded as, so the probe graph carries no ontology headers.
    headers = set(graph.subjects(RDF.type, OWL.Ontology))
    probes: dict[rdflib.URIRef, rdflib.URIRef] = {}
    tbox = rdflib.Graph()
    conditions: dict[rdflib.URIRef, list[rdflib.term.Node]] = {i: [] for i in individuals}

    def has_value(prop: rdflib.term.Node, value: rdflib.term.Node) -> rdflib.BNode:
        node = rdflib.BNode()
        tbox.add((node, RDF.type, OWL.Restriction))
        tbox.add((node, OWL.onProperty, prop))
        tbox.add((node, OWL.hasValue, value))
        return node

    # A probe keeps its individual's values as hasValue restrictions, so functional
    # properties, ranges and datatypes still constrain it; the asserted types and
    # property assertions themselves leave the graph.
    for s, p, o in graph:
        if s in headers:
            continue
        if s in members and p == RDF.type:
            if o != OWL.NamedIndividual and isinstance(o, rdflib.URIRef):
                conditions[s].append(o)
        elif s in members and (p in object_props or p in data_props):
            conditions[s].append(has_value(p, o))
            if o in members:
                inverse = rdflib.BNode()
                tbox.add((inverse, OWL.inverseOf, p))
                conditions[o].append(has_value(inverse, s))
        else:
            tbox.add((s, p, o))
    for n, individual in enumerate(individuals):
        probe = rdflib.URIRef(f"{_PROBE_NS}probe{n}")
        probes[probe] = individual
        tbox.add((probe, RDF.type, OWL.Class))
        for condition in conditions[individual]:
            tbox.add((probe, RDFS.subClassOf, condition))
    return tbox, probes


def _explain_inconsistency(graph: rdflib.Graph) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(unsatisfiable classes, explanation lines) for an inconsistent ontology."""
    tbox, probes = _probe_graph(graph)
    world = owlready2.World()
    world.get_ontology(_PROBE_NS).load(
        fileobj=io.BytesIO(tbox.serialize(format="nt", encoding="utf-8")), format="ntriples"
    )
    try:
        owlready2.sync_reasoner_hermit(world, infer_property_values=False, debug=0)
    except owlready2.OwlReadyInconsistentOntologyError:
        return (), ("the axioms alone (without any individual) are inconsistent",)
    except owlready2.OwlReadyJavaError as exc:
        raise OntologyError(f"HermiT failed: {exc}") from exc
    unsat: list[str] = []
    lines: list[str] = []
    for cls in world.inconsistent_classes():
        if cls is owlready2.Nothing:
            continue
        if rdflib.URIRef(cls.iri) in probes:
            individual = probes[rdflib.URIRef(cls.iri)]
            types = sorted(
                short_name(str(t))
                for t in graph.objects(individual, RDF.type)
                if isinstance(t, rdflib.URIRef) and t != OWL.NamedIndividual
            )
            lines.append(
                f"{short_name(str(individual))} cannot be an instance of {', '.join(types)} "
                "with the property values it has"
            )
        else:
            unsat.append(short_name(cls.iri))
    if not lines:
        lines.append(
            "no single individual's types explain it: the contradiction involves several "
            "individuals (functional properties, sameAs/differentFrom, nominals)"
        )
    return tuple(sorted(unsat)), tuple(sorted(lines))
