"""Read-only SPARQL over a projection store: checks, execution, result formats.

Queries see the projection's default graph (history, the current world and the
ontology) with the namespaces of `namespaces.py` predeclared, so the paper's
Listings run verbatim. It refuses updates; it has no time limit of
its own (the endpoint runs queries in a worker it can cancel, `query_worker.py`).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from pyoxigraph import (
    Literal,
    NamedNode,
    QueryBoolean,
    QueryResultsFormat,
    QuerySolutions,
    QueryTriples,
    RdfFormat,
    Store,
)

from orchestrator.errors import ConfigurationError, OrchestratorError, StoreError
from orchestrator.knowledge.namespaces import PREFIXES


class QuerySyntaxError(ConfigurationError):
    """The query does not parse; the message carries the parser's line:column."""


class UpdateNotAllowed(OrchestratorError):
    """A SPARQL UPDATE was sent to a read-only query interface."""


class ServiceNotAllowed(UpdateNotAllowed):
    """A federated query (SERVICE): it would make this process fetch arbitrary URLs."""


class QueryTimedOut(OrchestratorError):
    """A query ran past its time limit and was cancelled."""


#: Result formats by short name: (media type, pyoxigraph format for SELECT/ASK, for CONSTRUCT/DESCRIBE).
FORMATS: dict[str, tuple[str, QueryResultsFormat | None, RdfFormat]] = {
    "json": ("application/sparql-results+json", QueryResultsFormat.JSON, RdfFormat.N_TRIPLES),
    "xml": ("application/sparql-results+xml", QueryResultsFormat.XML, RdfFormat.RDF_XML),
    "csv": ("text/csv", QueryResultsFormat.CSV, RdfFormat.N_TRIPLES),
    "tsv": ("text/tab-separated-values", QueryResultsFormat.TSV, RdfFormat.N_TRIPLES),
    "turtle": ("text/turtle", None, RdfFormat.TURTLE),
    "ntriples": ("application/n-triples", None, RdfFormat.N_TRIPLES),
    "table": ("text/plain", None, RdfFormat.TURTLE),
}

_UPDATE_FORMS = ("INSERT", "DELETE", "LOAD", "CLEAR", "CREATE", "DROP", "COPY", "MOVE", "ADD", "WITH")
_SKIP = re.compile(r"(?:\s+|#[^\n]*)*")
_PROLOGUE_ITEM = re.compile(r"(?:PREFIX\s*[^\s:]*:\s*<[^>]*>)|(?:BASE\s*<[^>]*>)", re.IGNORECASE)
_FIRST_WORD = re.compile(r"[A-Za-z]+")


def is_update(query: str) -> bool:
    """Whether the text is a SPARQL UPDATE request (its first keyword after the prologue)."""
    position = 0
    while True:
        position = _SKIP.match(query, position).end()  # type: ignore[union-attr]
        item = _PROLOGUE_ITEM.match(query, position)
        if item is None:
            break
        position = item.end()
    word = _FIRST_WORD.match(query, position)
    return bool(word) and word.group(0).upper() in _UPDATE_FORMS


_LEXICAL_NOISE = re.compile(
    r'<[^<>"{}|^`\\\s]*>|"""(?:.|\n)*?"""|\'\'\'(?:.|\n)*?\'\'\'|"(?:[^"\\\n]|\\.)*"|\'(?:[^\'\\\n]|\\.)*\'|#[^\n]*'
)
_SERVICE = re.compile(r"(?<![:\w])SERVICE\b", re.IGNORECASE)


def uses_service(query: str) -> bool:
    """Whether the query has a SERVICE clause (outside IRIs, strings and comments)."""
    return bool(_SERVICE.search(_LEXICAL_NOISE.sub(" ", query)))


@dataclass(frozen=True, slots=True)
class QueryOutput:
    """A serialised answer: bytes and their media type."""

    body: bytes
    media_type: str


def run_query(store: Store, query: str, fmt: str = "json") -> QueryOutput:
    """Run a read-only query and serialise its answer in `fmt` (a key of FORMATS).

    Raises UpdateNotAllowed for an update, QuerySyntaxError with the parser's position.
    """
    if fmt not in FORMATS:
        raise ConfigurationError(f"unknown result format {fmt!r}: use one of {', '.join(FORMATS)}")
    if is_update(query):
        raise UpdateNotAllowed("SPARQL UPDATE is not allowed: this interface is read-only")
    if uses_service(query):
        raise ServiceNotAllowed("SERVICE (federated query) is not allowed: this interface answers from its own store")
    try:
        result = store.query(query, prefixes=PREFIXES)
    except SyntaxError as exc:
        raise QuerySyntaxError(f"malformed SPARQL query: {_one_line(str(exc))}") from None
    except OSError as exc:
        raise StoreError(f"query failed: {_one_line(str(exc))}") from None
    try:
        return _serialise(result, fmt)
    except OSError as exc:
        # Evaluation is lazy: errors while reading the store surface here.
        raise StoreError(f"query failed: {_one_line(str(exc))}") from None


def _serialise(result: QuerySolutions | QueryBoolean | QueryTriples, fmt: str) -> QueryOutput:
    media_type, results_format, rdf_format = FORMATS[fmt]
    if fmt == "table":
        return QueryOutput(render_table(result).encode(), media_type)
    if isinstance(result, QueryTriples):
        rdf_media = {RdfFormat.TURTLE: "text/turtle", RdfFormat.RDF_XML: "application/rdf+xml"}
        return QueryOutput(
            result.serialize(format=rdf_format) or b"", rdf_media.get(rdf_format, "application/n-triples")
        )
    assert results_format is not None
    return QueryOutput(result.serialize(format=results_format) or b"", media_type)


def render_table(result: QuerySolutions | QueryBoolean | QueryTriples) -> str:
    """A plain-text table of a SELECT (prefixed names), `true`/`false` for ASK, Turtle for CONSTRUCT."""
    if isinstance(result, QueryBoolean):
        return "true\n" if bool(result) else "false\n"
    if isinstance(result, QueryTriples):
        return (result.serialize(format=RdfFormat.TURTLE) or b"").decode()
    names = [v.value for v in result.variables]
    rows = [[_short(solution[name]) for name in names] for solution in result]
    widths = [max([len(n) + 1] + [len(r[i]) for r in rows]) for i, n in enumerate(names)]
    lines = ["  ".join(f"?{n}".ljust(w) for n, w in zip(names, widths, strict=True)).rstrip()]
    lines.append("  ".join("-" * w for w in widths))
    lines += ["  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip() for r in rows]
    lines.append(f"({len(rows)} row{'s' if len(rows) != 1 else ''})")
    return "\n".join(lines) + "\n"


def _short(term: object) -> str:
    if term is None:
        return ""
    if isinstance(term, NamedNode):
        for prefix, namespace in PREFIXES.items():
            if term.value.startswith(namespace):
                return f"{prefix}:{term.value[len(namespace) :]}"
        return f"<{term.value}>"
    if isinstance(term, Literal):
        return term.value
    return str(term)


def _one_line(message: str, limit: int = 240) -> str:
    flat = " ".join(message.split())
    return flat if len(flat) <= limit else flat[: limit - 3] + "..."
