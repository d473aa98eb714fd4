"""Terms as N-Triples text, for building history lines the store parses in one call.

Folding builds text and lets pyoxigraph parse it, several times faster than
constructing pyoxigraph term objects one by one. Local names are percent-encoded
so any id stays a valid IRI; literals are escaped. It holds no state but a cache.
"""

from __future__ import annotations

import json
import math
import re
from functools import lru_cache
from urllib.parse import quote

from orchestrator.knowledge.namespaces import AMR, DUL, FRO, HIST, OCRA, ON, RDF, RDFS, XSD
from orchestrator.knowledge.terms import IRI_SAFE


@lru_cache(maxsize=65536)
def _iri(namespace: str, local: str) -> str:
    return f"<{namespace}{quote(local, safe=IRI_SAFE)}>"


def amr(local: str) -> str:
    return _iri(AMR, local)


def on(local: str) -> str:
    return _iri(ON, local)


def fro(local: str) -> str:
    return _iri(FRO, local)


def dul(local: str) -> str:
    return _iri(DUL, local)


def ocra(local: str) -> str:
    return _iri(OCRA, local)


#: Finds a character `quote(..., safe=IRI_SAFE)` would encode; most ids have none, and quote is slow.
_NEEDS_QUOTING = re.compile("[^A-Za-z0-9_.~" + re.escape(IRI_SAFE) + "]").search
#: Finds a character a JSON string literal escapes (json.dumps with ensure_ascii=False).
_NEEDS_ESCAPING = re.compile(r'["\\\x00-\x1f]').search


def hist(path: str) -> str:
    if _NEEDS_QUOTING(path) is None:
        return f"<{HIST}{path}>"
    return f"<{HIST}{quote(path, safe=IRI_SAFE)}>"


def integer(value: int) -> str:
    return f'"{int(value)}"^^<{XSD}integer>'


def double(value: float) -> str:
    number = float(value)
    lexical = (
        repr(number) if math.isfinite(number) else ("NaN" if number != number else ("INF" if number > 0 else "-INF"))
    )
    return f'"{lexical}"^^<{XSD}double>'


def text(value: str) -> str:
    if _NEEDS_ESCAPING(value) is None:
        return f'"{value}"'
    return json.dumps(value, ensure_ascii=False)


RDF_TYPE = f"<{RDF}type>"
RDFS_LABEL = f"<{RDFS}label>"
FROM_EVENT = amr("fromEvent")
POSITION = amr("position")
SIM_TIME = amr("simTime")
OF_MISSION = amr("ofMission")
SOSA = "http://www.w3.org/ns/sosa/"
SOSA_OBSERVATION = f"<{SOSA}Observation>"
SOSA_RESULT = f"<{SOSA}hasSimpleResult>"
SOSA_FEATURE = f"<{SOSA}hasFeatureOfInterest>"
