"""Where a statement is written: the file and line of each triple of the ontology's Turtle files.

rdflib's graphs keep no positions, so an error about a triple (a rule naming an unknown
strategy) could name no line. `StatementIndex` parses the files again with rdflib's Turtle
parser and notes the line the parser is on as it emits each triple (RDF/XML files are
indexed by file only). It is for error messages: built when one is needed, never on the
path of a decision.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import rdflib
from rdflib.plugins.parsers.notation3 import RDFSink, SinkParser

Key = tuple[rdflib.term.Node, rdflib.term.Node, rdflib.term.Node]


class _LineSink(RDFSink):
    """An RDFSink that notes the parser's current line with each statement."""

    def __init__(self, graph: rdflib.Graph, lines: dict[Key, int]) -> None:
        super().__init__(graph)
        self.lines = lines
        self.parser: SinkParser | None = None

    def makeStatement(self, quadruple, why=None) -> None:
        f, p, s, o = quadruple
        assert self.parser is not None
        key = (self.normalise(f, s), self.normalise(f, p), self.normalise(f, o))
        self.lines.setdefault(key, self.parser.lines + 1)
        super().makeStatement(quadruple, why)


class StatementIndex:
    """For each triple, every (file, line) that states it; for RDF/XML files, the file with line 0."""

    def __init__(self, files: Iterable[Path]) -> None:
        self._where: dict[Key, list[tuple[Path, int]]] = {}
        for path in files:
            for key, line in _statements(path).items():
                self._where.setdefault(key, []).append((path, line))

    def where(self, subject=None, predicate=None, obj=None) -> list[tuple[Path, int]]:
        """Where triples matching the pattern (None: any) are stated, in file then line order."""
        found = {
            place
            for (s, p, o), places in self._where.items()
            if (subject is None or s == subject) and (predicate is None or p == predicate) and (obj is None or o == obj)
            for place in places
        }
        return sorted(found, key=lambda place: (str(place[0]), place[1]))

    def first(self, subject=None, predicate=None, obj=None) -> str | None:
        """`file:line` (or `file`) of the first statement matching the pattern, or None."""
        places = self.where(subject, predicate, obj)
        if not places:
            return None
        path, line = places[0]
        return f"{path}:{line}" if line else str(path)


def _statements(path: Path) -> dict[Key, int]:
    lines: dict[Key, int] = {}
    if path.suffix != ".ttl":
        graph = rdflib.Graph().parse(path, format="xml")
        return {triple: 0 for triple in graph}
    graph = rdflib.Graph()
    sink = _LineSink(graph, lines)
    parser = SinkParser(sink, baseURI=path.resolve().as_uri(), turtle=True)
    sink.parser = parser
    parser.feed(path.read_bytes())
    return lines
