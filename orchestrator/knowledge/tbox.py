"""The shipped ontology files as pyoxigraph triples, for the world model and the projection.

Queries over the world and the history can then follow `rdfs:subClassOf*` (a
failure counted under its taxonomy parents, a location under on:location).
Blank nodes are skolemised per file so every load yields the same triples. It
does no reasoning and no validation beyond parsing (that is `ontology.py`).
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from pyoxigraph import RdfFormat, Triple

from orchestrator.knowledge.world_delta import parse_rdf
from orchestrator.resources import data_path

_FORMATS = {".ttl": RdfFormat.TURTLE, ".owl": RdfFormat.RDF_XML, ".rdf": RdfFormat.RDF_XML}
WORLD_VOCABULARY = "world-vocabulary.ttl"


def _file_triples(path: Path) -> tuple[Triple, ...]:
    return parse_rdf(path.read_bytes(), _FORMATS[path.suffix], f"genid/ontology/{path.stem}", str(path))


@lru_cache(maxsize=1)
def ontology_triples() -> tuple[Triple, ...]:
    """Every triple of the ontology folder's files, in file-name order."""
    folder = data_path("ontology")
    files = sorted(p for p in folder.iterdir() if p.suffix in _FORMATS) if folder.is_dir() else []
    return tuple(t for path in files for t in _file_triples(path))


@lru_cache(maxsize=1)
def world_vocabulary_triples() -> tuple[Triple, ...]:
    """The TBox of the lab world (classes of `on:`, the world properties); empty if not shipped."""
    path = data_path("ontology", WORLD_VOCABULARY)
    return _file_triples(path) if path.is_file() else ()
