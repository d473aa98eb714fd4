"""The project's error hierarchy: one root, a few meaningful subclasses.

Library exceptions (SQLAlchemy, psycopg, owlready2, pddl, ...) are translated
into these at the boundary that raised them, so callers and the CLI deal with
one family. Every message says what was wrong and where.
"""

from __future__ import annotations


class OrchestratorError(Exception):
    """Root of every error amrorch raises on purpose."""


class ConfigurationError(OrchestratorError):
    """A setting, file or command-line option is invalid."""


class StoreError(OrchestratorError):
    """The event store could not do what was asked."""


class StoreUnavailable(StoreError):
    """The database cannot be reached (the message names the URL, never its password)."""


class ConcurrencyError(StoreError):
    """An append's expected stream version did not match the stream's actual version."""

    def __init__(self, stream_id: str, expected: int, actual: int) -> None:
        self.stream_id = stream_id
        self.expected = expected
        self.actual = actual
        super().__init__(f"stream {stream_id!r}: expected version {expected}, actual version {actual}")


class FencingError(StoreError):
    """An append carried a lease epoch that is no longer current: another worker owns the stream."""


class EventEncodingError(StoreError):
    """An event could not be serialised to JSON; nothing was written."""


class EventDecodingError(StoreError):
    """A stored event could not be decoded (unknown type or schema version, bad payload)."""

    def __init__(self, position: int, message: str) -> None:
        self.position = position
        super().__init__(f"event at position {position}: {message}")


class PlanningError(OrchestratorError):
    """PDDL generation, parsing or planning failed."""


class OntologyError(OrchestratorError):
    """The ontology could not be loaded, or is inconsistent."""


class ReplayDivergence(OrchestratorError):
    """Replaying the log re-derived a decision that differs from the recorded one."""
