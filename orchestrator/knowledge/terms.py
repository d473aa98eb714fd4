"""pyoxigraph terms for the namespaces of `namespaces.py`, and name <-> IRI helpers.

Shared by the world model, the projection and the query layer so every module
spells a term the same way. It holds no state beyond an IRI cache.
"""

from __future__ import annotations

from functools import lru_cache
from urllib.parse import quote, unquote

from pyoxigraph import Literal, NamedNode

from orchestrator.knowledge.namespaces import AMR, DUL, FRO, HIST, OCRA, ON, RDF, RDFS, SSN, XSD

#: Characters kept as they are in local names; everything else is percent-encoded.
IRI_SAFE = "-._~!$&'()*+,;=:@/"

XSD_INTEGER = NamedNode(XSD + "integer")
XSD_DECIMAL = NamedNode(XSD + "decimal")
XSD_DOUBLE = NamedNode(XSD + "double")
XSD_BOOLEAN = NamedNode(XSD + "boolean")

RDF_TYPE = NamedNode(RDF + "type")
RDFS_LABEL = NamedNode(RDFS + "label")
RDFS_SUBCLASS_OF = NamedNode(RDFS + "subClassOf")


@lru_cache(maxsize=65536)
def iri(namespace: str, local: str) -> NamedNode:
    """The named node `namespace + local`, the local name percent-encoded as `ntriples.py` does."""
    return NamedNode(namespace + quote(local, safe=IRI_SAFE))


def amr(local: str) -> NamedNode:
    return iri(AMR, local)


def on(local: str) -> NamedNode:
    return iri(ON, local)


def fro(local: str) -> NamedNode:
    return iri(FRO, local)


def dul(local: str) -> NamedNode:
    return iri(DUL, local)


def ocra(local: str) -> NamedNode:
    return iri(OCRA, local)


def ssn(local: str) -> NamedNode:
    return iri(SSN, local)


def hist(path: str) -> NamedNode:
    return iri(HIST, path)


def local_name(term: object) -> str:
    """The local name of an `on:` or `amr:` IRI; any other term as its plain value."""
    value = term if type(term) is str else getattr(term, "value", None)
    if value is None:
        value = str(term)
    for namespace in (ON, AMR):
        if value.startswith(namespace):
            return unquote(value[len(namespace) :])
    return value


def integer(value: int) -> Literal:
    return Literal(str(int(value)), datatype=XSD_INTEGER)


def double(value: float) -> Literal:
    return Literal(repr(float(value)), datatype=XSD_DOUBLE)


def boolean(value: bool) -> Literal:
    return Literal("true" if value else "false", datatype=XSD_BOOLEAN)


def text(value: str) -> Literal:
    return Literal(value)
