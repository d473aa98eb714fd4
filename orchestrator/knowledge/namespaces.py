"""Namespace IRIs shared by the ontology files, the world model and the SPARQL projection.

Borrowed terms keep their source's real IRI (MIREOT style); FailRecOnt publishes
no OWL file, so its terms get a project IRI under `fro:`.
"""

from __future__ import annotations

#: The project's own terms: failure kinds, recovery strategies, statuses, rules.
AMR = "https://w3id.org/amrorch/ontology#"
#: FailRecOnt terms (TaskFailure, FailureSymptom, FailureNarrative, FailureDiagnosis).
FRO = "https://w3id.org/amrorch/failrecont#"
#: The paper's namespace for world individuals, so Listings 1 and 2 run verbatim.
ON = "http://www.semanticweb.org/idmind#"
#: Individuals folded from the event log (missions, plans, failures, events).
HIST = "https://w3id.org/amrorch/history/"

DUL = "http://www.ontologydesignpatterns.org/ont/dul/DUL.owl#"
CORA = "http://purl.org/ieee1872-owl/cora-bare#"
SSN = "http://www.w3.org/ns/ssn/"
OCRA = "http://www.iri.upc.edu/groups/perception/OCRA/ont/ocra.owl#"

RDF = "http://www.w3.org/1999/02/22-rdf-syntax-ns#"
RDFS = "http://www.w3.org/2000/01/rdf-schema#"
OWL = "http://www.w3.org/2002/07/owl#"
XSD = "http://www.w3.org/2001/XMLSchema#"

PREFIXES: dict[str, str] = {
    "amr": AMR,
    "fro": FRO,
    "on": ON,
    "hist": HIST,
    "dul": DUL,
    "cora": CORA,
    "ssn": SSN,
    "ocra": OCRA,
    "rdf": RDF,
    "rdfs": RDFS,
    "owl": OWL,
    "xsd": XSD,
}


def sparql_prefixes() -> str:
    """PREFIX lines for every namespace above, to prepend to queries."""
    return "".join(f"PREFIX {p}: <{iri}>\n" for p, iri in PREFIXES.items())
