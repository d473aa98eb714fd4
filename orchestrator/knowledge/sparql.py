"""Read-only SPARQL over a projection store: checks, execution, result formats.

Queries see the projection's default graph (history, the current world and the
ontology) with the namespaces of `namespaces.py` predeclared, so the paper's
Listings run verbatim; a request may name its dataset (`Dataset`). It refuses updates;
it has no time limit of its own (the endpoint runs queries in a worker it can cancel,
`query_worker.py`); result formats and their choice are `result_formats.py`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from pyoxigraph import (
    Literal,
    NamedNode,
    QueryBoolean,
    QuerySolutions,
    QueryTriples,
    RdfFormat,
    Store,
)

from orchestrator.errors import ConfigurationError, OrchestratorError, StoreError
from orchestrator.knowledge.namespaces import PREFIXES
from orchestrator.knowledge.result_formats import (
    FORMAT_NAMES,
    GRAPH_FORMATS,
    SOLUTION_FORMATS,
    MalformedAccept,
    NotAcceptable,
    ResultPreference,
    excerpt,
)


class QuerySyntaxError(ConfigurationError):
    """The query does not parse; the message carries the parser's line:column."""


class UpdateNotAllowed(OrchestratorError):
    """A SPARQL UPDATE was sent to a read-only query interface."""


class ServiceNotAllowed(UpdateNotAllowed):
    """A federated query (SERVICE): it would make this process fetch arbitrary URLs."""


class QueryTimedOut(OrchestratorError):
    """A query ran past its time limit and was cancelled."""


class DatasetError(ConfigurationError):
    """`default-graph-uri` / `named-graph-uri` name a graph that is no IRI or that the store does not hold."""


@dataclass(frozen=True, slots=True)
class Dataset:
    """The RDF dataset a request names (SPARQL 1.1 Protocol `default-graph-uri`, `named-graph-uri`).

    Unspecified (both empty): the query's FROM / FROM NAMED, else the store's default graph and
    every named graph. Specified: exactly these graphs, in place of the query's own FROM clauses.
    """

    default_graphs: tuple[str, ...] = ()
    named_graphs: tuple[str, ...] = ()

    @property
    def specified(self) -> bool:
        return bool(self.default_graphs or self.named_graphs)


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


def run_query(
    store: Store, query: str, fmt: str | ResultPreference = "json", dataset: Dataset | None = None
) -> QueryOutput:
    """Run a read-only query and serialise its answer in the format `fmt` names or prefers.

    `fmt`: a short name (FORMAT_NAMES; "table" for a plain-text table) or the endpoint's
    ResultPreference. Raises UpdateNotAllowed for an update, QuerySyntaxError with the parser's
    position, DatasetError, NotAcceptable, MalformedAccept.
    """
    if isinstance(fmt, str) and fmt != "table" and fmt not in FORMAT_NAMES:
        raise ConfigurationError(f"unknown result format {fmt!r}: use table or one of {', '.join(FORMAT_NAMES)}")
    preference = ResultPreference.named(fmt) if isinstance(fmt, str) else fmt
    if is_update(query):
        raise UpdateNotAllowed("SPARQL UPDATE is not allowed: this interface is read-only")
    if uses_service(query):
        raise ServiceNotAllowed("SERVICE (federated query) is not allowed: this interface answers from its own store")
    options = _dataset_options(store, dataset) if dataset is not None and dataset.specified else {}
    try:
        result = store.query(query, prefixes=PREFIXES, **options)
    except SyntaxError as exc:
        raise QuerySyntaxError(f"malformed SPARQL query: {_one_line(str(exc))}") from None
    except OSError as exc:
        raise StoreError(f"query failed: {_one_line(str(exc))}") from None
    try:
        return _serialise(result, preference)
    except OSError as exc:
        # Evaluation is lazy: errors while reading the store surface here.
        raise StoreError(f"query failed: {_one_line(str(exc))}") from None


def _dataset_options(store: Store, dataset: Dataset) -> dict[str, list[NamedNode]]:
    """pyoxigraph's query options for a dataset, each graph checked to be one the store holds."""
    held = {g.value for g in store.named_graphs() if isinstance(g, NamedNode)}

    def graphs(parameter: str, iris: tuple[str, ...]) -> list[NamedNode]:
        nodes = []
        for iri in iris:
            try:
                node = NamedNode(iri)
            except ValueError:
                raise DatasetError(f"{parameter} {excerpt(iri)!r} is not an absolute IRI") from None
            if iri not in held:
                raise DatasetError(
                    f"{parameter} <{excerpt(iri)}>: no such graph here, and this endpoint loads none from the web "
                    f"(its graphs: {', '.join(f'<{g}>' for g in sorted(held)) or 'none'})"
                )
            nodes.append(node)
        return nodes

    # The protocol's dataset is exactly what it names: without default-graph-uri the default
    # graph is empty, without named-graph-uri there are no named graphs.
    return {
        "default_graph": graphs("default-graph-uri", dataset.default_graphs),
        "named_graphs": graphs("named-graph-uri", dataset.named_graphs),
    }


def _serialise(result: QuerySolutions | QueryBoolean | QueryTriples, preference: ResultPreference) -> QueryOutput:
    if preference.formats == ("table",):
        return QueryOutput(render_table(result).encode(), "text/plain")
    chosen = preference.choose(GRAPH_FORMATS if isinstance(result, QueryTriples) else SOLUTION_FORMATS)
    return QueryOutput(result.serialize(format=chosen.writer) or b"", chosen.media_type)  # type: ignore[arg-type]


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


__all__ = [
    "Dataset",
    "DatasetError",
    "MalformedAccept",
    "NotAcceptable",
    "QueryOutput",
    "QuerySyntaxError",
    "QueryTimedOut",
    "ResultPreference",
    "ServiceNotAllowed",
    "UpdateNotAllowed",
    "is_update",
    "render_table",
    "run_query",
    "uses_service",
]
