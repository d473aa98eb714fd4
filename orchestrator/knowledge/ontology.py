"""Load the domain ontology in `ontology/` and answer taxonomy questions about it.

Files are Turtle (.ttl) or RDF/XML (.owl, .rdf). Each is parsed with rdflib first,
so a syntax error names its file and line, then handed to owlready2 in a fresh
`World` (never the global default world). HermiT lives in `reasoning.py`, the
recovery rules in `rules.py`; this module does no reasoning.
"""

from __future__ import annotations

import io
import xml.sax
from collections.abc import Iterable, Sequence
from functools import lru_cache
from pathlib import Path

import owlready2
import rdflib
from rdflib.namespace import OWL, RDF, RDFS
from rdflib.plugins.parsers.notation3 import BadSyntax

from orchestrator.errors import OntologyError
from orchestrator.knowledge.namespaces import AMR, FRO
from orchestrator.resources import data_path

_FORMATS = {".ttl": "turtle", ".owl": "xml", ".rdf": "xml"}
TASK_FAILURE = rdflib.URIRef(FRO + "TaskFailure")
DEFAULT_NARRATIVE = rdflib.URIRef(AMR + "defaultNarrative")

PathsArg = Sequence[str | Path] | None


def ontology_files(paths: PathsArg = None) -> tuple[Path, ...]:
    """The ontology files to load: `paths` (folders expand to their files), else the shipped ones."""
    sources = [data_path("ontology")] if paths is None else [Path(p) for p in paths]
    files: list[Path] = []
    for source in sources:
        if source.is_dir():
            files.extend(sorted(p for p in source.iterdir() if p.suffix in _FORMATS))
        elif source.is_file():
            if source.suffix not in _FORMATS:
                raise OntologyError(f"{source}: not an ontology file (expected .ttl, .owl or .rdf)")
            files.append(source)
        else:
            raise OntologyError(f"{source}: no such ontology file or folder")
    if not files:
        raise OntologyError(f"no ontology files in {', '.join(str(s) for s in sources)}")
    return tuple(files)


def parse_file(path: Path) -> rdflib.Graph:
    """Parse one ontology file; a syntax error becomes an OntologyError naming file and line."""
    graph = rdflib.Graph()
    try:
        graph.parse(path, format=_FORMATS[path.suffix])
    except BadSyntax as exc:
        why = getattr(exc, "_why", "bad syntax")
        raise OntologyError(f"{path}:{_bad_syntax_line(exc)}: Turtle syntax error: {why}") from exc
    except xml.sax.SAXParseException as exc:
        raise OntologyError(f"{path}:{exc.getLineNumber()}: RDF/XML syntax error: {exc.getMessage()}") from exc
    except Exception as exc:  # rdflib raises plain exceptions for bad RDF/XML structure
        raise OntologyError(f"{path}: cannot parse: {exc}") from exc
    return graph


def _bad_syntax_line(exc: BadSyntax) -> int:
    """The 1-based line of a Turtle error.

    rdflib's own `lines` counter can count a newline twice (seen at end of file), so
    the line is recomputed from the offset it reports; `lines` is the fallback.
    """
    text, offset = getattr(exc, "_str", None), getattr(exc, "_i", None)
    if isinstance(text, bytes) and isinstance(offset, int):
        return text[:offset].count(b"\n") + 1
    return exc.lines + 1


def read_graphs(paths: PathsArg = None) -> tuple[tuple[Path, rdflib.Graph], ...]:
    """Each ontology file with its parsed graph, in load order."""
    return tuple((path, parse_file(path)) for path in ontology_files(paths))


@lru_cache(maxsize=8)
def _union_graph(key: tuple[tuple[str, int, int], ...]) -> rdflib.Graph:
    union = rdflib.Graph()
    for name, _mtime, _size in key:
        union += parse_file(Path(name))
    return union


def _files_key(paths: PathsArg) -> tuple[tuple[str, int, int], ...]:
    return _shipped_files_key() if paths is None else _stat_key(ontology_files(paths))


@lru_cache(maxsize=1)
def _shipped_files_key() -> tuple[tuple[str, int, int], ...]:
    # The package's own files are looked at once per process (diagnosis asks at every failure), as
    # the recovery rules read from them are; files named by the caller are looked at on each call.
    return _stat_key(ontology_files(None))


def _stat_key(files: tuple[Path, ...]) -> tuple[tuple[str, int, int], ...]:
    # mtime and size: an edited file is re-read even on a file system with coarse mtimes.
    stats = ((p, p.stat()) for p in files)
    return tuple((str(p), st.st_mtime_ns, st.st_size) for p, st in stats)


def read_graph(paths: PathsArg = None) -> rdflib.Graph:
    """All ontology files in one rdflib graph (cached per file set and mtime -- the shipped files' as
    first seen in the process: do not modify it)."""
    return _union_graph(_files_key(paths))


@lru_cache(maxsize=8)
def _term_index(key: tuple[tuple[str, int, int], ...]) -> dict[str, tuple[str, ...]]:
    index: dict[str, set[str]] = {}
    for s in _union_graph(key).subjects(RDF.type, None):
        if isinstance(s, rdflib.URIRef):
            index.setdefault(_local(s), set()).add(str(s))
    return {name: tuple(sorted(iris)) for name, iris in index.items()}


def _ontology_iri(path: Path, graph: rdflib.Graph) -> str:
    declared = sorted(str(s) for s in graph.subjects(RDF.type, OWL.Ontology) if isinstance(s, rdflib.URIRef))
    return declared[0] if declared else path.resolve().as_uri()


def load_ontology(paths: PathsArg = None) -> owlready2.World:
    """A fresh owlready2 World holding every ontology file (one owlready2 ontology per file)."""
    world = owlready2.World()
    for path, graph in read_graphs(paths):
        if (None, OWL.imports, None) in graph:
            # Imports would make owlready2 fetch from the web; the files are loaded as a set.
            raise OntologyError(f"{path}: owl:imports is not supported; list the imported file instead")
        data = graph.serialize(format="nt", encoding="utf-8")
        try:
            world.get_ontology(_ontology_iri(path, graph)).load(
                fileobj=io.BytesIO(data), format="ntriples", reload=True
            )
        except Exception as exc:
            raise OntologyError(f"{path}: owlready2 cannot load it: {exc}") from exc
    return world


# -- taxonomy -------------------------------------------------------------------------


def _local(iri: rdflib.term.Node) -> str:
    text = str(iri)
    return text.rsplit("#", 1)[-1].rsplit("/", 1)[-1]


def _failure_classes(graph: rdflib.Graph) -> dict[str, rdflib.URIRef]:
    """Local name -> IRI of fro:TaskFailure and every named class below it."""
    found = {"TaskFailure": TASK_FAILURE}
    frontier = [TASK_FAILURE]
    while frontier:
        parent = frontier.pop()
        for child in graph.subjects(RDFS.subClassOf, parent):
            if isinstance(child, rdflib.URIRef) and _local(child) not in found:
                found[_local(child)] = child
                frontier.append(child)
    return found


def failure_kinds(paths: PathsArg = None) -> tuple[str, ...]:
    """Local names of fro:TaskFailure and all its subclasses, sorted."""
    return _failure_kinds(_files_key(paths))


@lru_cache(maxsize=8)
def _failure_kinds(key: tuple[tuple[str, int, int], ...]) -> tuple[str, ...]:
    return tuple(sorted(_failure_classes(_union_graph(key))))


def _resolve_kind(graph: rdflib.Graph, kind: str) -> rdflib.URIRef:
    classes = _failure_classes(graph)
    name = _local(kind.split(":", 1)[1] if kind.startswith(("amr:", "fro:")) else kind)
    if name not in classes:
        raise OntologyError(
            f"unknown failure kind {kind!r}: not fro:TaskFailure or a subclass of it "
            f"(known: {', '.join(sorted(classes))})"
        )
    return classes[name]


def _ancestors(graph: rdflib.Graph, start: rdflib.URIRef) -> list[rdflib.URIRef]:
    """`start` and its named superclasses up to fro:TaskFailure, nearest first, ties by IRI."""
    order: list[rdflib.URIRef] = []
    level: Iterable[rdflib.URIRef] = [start]
    seen: set[rdflib.URIRef] = set()
    while level:
        nxt: set[rdflib.URIRef] = set()
        for node in sorted(level):
            if node in seen:
                continue
            seen.add(node)
            order.append(node)
            if node != TASK_FAILURE:
                nxt.update(p for p in graph.objects(node, RDFS.subClassOf) if isinstance(p, rdflib.URIRef))
        level = sorted(nxt - seen)
    return order


def term_iri(name: str, paths: PathsArg = None) -> str:
    """The full IRI of a term the ontology declares, from its local name (e.g. TaskFailure -> fro:).

    Lets callers holding names from `failure_taxonomy` or `RecoveryRules` write triples
    without guessing the namespace; a name declared in two namespaces is an error.
    """
    matches = _term_index(_files_key(paths)).get(name, ())
    if len(matches) != 1:
        found = f"declared as {', '.join(matches)}" if matches else "not declared"
        raise OntologyError(f"term {name!r} is {found} in the ontology")
    return matches[0]


def failure_taxonomy(kind: str, paths: PathsArg = None) -> tuple[str, ...]:
    """The kind and its ancestors up to TaskFailure, nearest first.

    `failure_taxonomy("ObjectNotFound")` is `("ObjectNotFound", "InaccurateInventory",
    "TaskFailure")`. Accepts a local name, `amr:`/`fro:` prefixed name or full IRI.
    """
    return _taxonomy(_files_key(paths), kind)


@lru_cache(maxsize=256)
def _taxonomy(key: tuple[tuple[str, int, int], ...], kind: str) -> tuple[str, ...]:
    graph = _union_graph(key)
    return tuple(_local(c) for c in _ancestors(graph, _resolve_kind(graph, kind)))


def default_narrative(kind: str, paths: PathsArg = None) -> str:
    """Local name of the narrative the nearest class in the kind's taxonomy names as its default."""
    return _default_narrative(_files_key(paths), kind)


@lru_cache(maxsize=256)
def _default_narrative(key: tuple[tuple[str, int, int], ...], kind: str) -> str:
    graph = _union_graph(key)
    for cls in _ancestors(graph, _resolve_kind(graph, kind)):
        narratives = sorted(graph.objects(cls, DEFAULT_NARRATIVE))
        if len(narratives) > 1:
            raise OntologyError(f"{_local(cls)} has {len(narratives)} amr:defaultNarrative values; expected one")
        if narratives:
            return _local(narratives[0])
    raise OntologyError(f"no amr:defaultNarrative for {kind!r} or any of its superclasses")


# The reasoner is its own module; re-exported so callers need one import. Imported
# last because reasoning.py builds on the loaders above.
from orchestrator.knowledge.reasoning import ConsistencyReport, check_consistency  # noqa: E402

__all__ = [
    "ConsistencyReport",
    "check_consistency",
    "default_narrative",
    "failure_kinds",
    "failure_taxonomy",
    "load_ontology",
    "ontology_files",
    "parse_file",
    "read_graph",
    "read_graphs",
    "term_iri",
]
