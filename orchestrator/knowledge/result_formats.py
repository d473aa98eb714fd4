"""The serialisations of a SPARQL answer and the choice among them (`format=` values, then Accept).

SELECT and ASK answers are solutions (SPARQL JSON, XML, CSV, TSV); CONSTRUCT and DESCRIBE
answers are graphs (Turtle, N-Triples, RDF/XML, JSON-LD, N3), all written by pyoxigraph.
The choice depends on the answer's kind, so it is made once the query has run. Accept
q-values and media ranges are matched with python-mimeparse. This module runs no query.
"""

from __future__ import annotations

from dataclasses import dataclass

import mimeparse
from pyoxigraph import QueryResultsFormat, RdfFormat

from orchestrator.errors import ConfigurationError, OrchestratorError


class NotAcceptable(OrchestratorError):
    """No format the client accepts exists for the answer's kind (HTTP 406)."""


class MalformedAccept(ConfigurationError):
    """The Accept header does not parse (HTTP 400)."""


@dataclass(frozen=True, slots=True)
class ResultFormat:
    """One serialisation: its short name, media type, and the other names that select it."""

    name: str
    media_type: str
    writer: QueryResultsFormat | RdfFormat
    #: Other media types (matched against Accept).
    media_aliases: tuple[str, ...] = ()
    #: Other short names (matched against `format=`).
    name_aliases: tuple[str, ...] = ()

    def media_types(self) -> tuple[str, ...]:
        return (self.media_type, *self.media_aliases)

    def names(self) -> tuple[str, ...]:
        return (self.name, *self.name_aliases, *self.media_types())


#: Formats of SELECT and ASK answers, the server's preference first.
SOLUTION_FORMATS = (
    ResultFormat("json", "application/sparql-results+json", QueryResultsFormat.JSON, ("application/json",)),
    ResultFormat("xml", "application/sparql-results+xml", QueryResultsFormat.XML, ("application/xml", "text/xml")),
    ResultFormat("csv", "text/csv", QueryResultsFormat.CSV),
    ResultFormat("tsv", "text/tab-separated-values", QueryResultsFormat.TSV),
)
#: Formats of CONSTRUCT and DESCRIBE answers (graphs), the server's preference first.
GRAPH_FORMATS = (
    ResultFormat("turtle", "text/turtle", RdfFormat.TURTLE, ("application/x-turtle", "application/turtle"), ("ttl",)),
    ResultFormat("ntriples", "application/n-triples", RdfFormat.N_TRIPLES, (), ("nt", "n-triples")),
    ResultFormat(
        "rdfxml", "application/rdf+xml", RdfFormat.RDF_XML, ("application/xml", "text/xml"), ("rdf+xml", "rdf", "xml")
    ),
    ResultFormat("jsonld", "application/ld+json", RdfFormat.JSON_LD, ("application/json",), ("json-ld", "json")),
    ResultFormat("n3", "text/n3", RdfFormat.N3, ("text/rdf+n3",)),
)
#: Every short name a caller may give (the CLI's --format, the endpoint's `format=`).
FORMAT_NAMES = tuple(dict.fromkeys(n for f in SOLUTION_FORMATS + GRAPH_FORMATS for n in (f.name, *f.name_aliases)))


@dataclass(frozen=True, slots=True)
class ResultPreference:
    """What a client asked for: `format=` values (the first that fits the answer wins), else Accept."""

    formats: tuple[str, ...] = ()
    accept: str | None = None

    @classmethod
    def named(cls, name: str) -> ResultPreference:
        return cls(formats=(name,))

    def choose(self, formats: tuple[ResultFormat, ...]) -> ResultFormat:
        """The format to answer in among `formats` (one kind); raises NotAcceptable or MalformedAccept."""
        if self.formats:
            for wanted in self.formats:
                key = wanted.split(";")[0].strip().lower()
                for candidate in formats:
                    if key in candidate.names():
                        return candidate
            raise NotAcceptable(
                f"format {excerpt(', '.join(self.formats))!r}: this answer is available as "
                f"{', '.join(f.name for f in formats)}"
            )
        if self.accept is None or not self.accept.strip():
            return formats[0]
        # mimeparse breaks ties in favour of the last supported type: the server's preference last,
        # each format's own media type after every alias (`text/*` is CSV, not text/xml).
        supported = [m for f in reversed(formats) for m in f.media_aliases] + [f.media_type for f in reversed(formats)]
        try:
            best = mimeparse.best_match(supported, self.accept)
        except (mimeparse.MimeTypeParseException, ValueError, IndexError):
            raise MalformedAccept(f"malformed Accept header {excerpt(self.accept)!r}") from None
        if not best:
            raise NotAcceptable(
                f"Accept {excerpt(self.accept)!r}: this answer is available as "
                f"{', '.join(f.media_type for f in formats)}"
            )
        return next(f for f in formats if best in f.media_types())


def excerpt(text: str, limit: int = 80) -> str:
    """At most `limit` characters of client input, for an error message that must not echo it whole."""
    return text if len(text) <= limit else text[: limit - 3] + "..."
