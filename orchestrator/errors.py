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
    """The database cannot be reached or refused for a passing reason (connection lost, server
    restarting, serialization failure, lock timeout): retryable. The message names the URL, never its
    password; `original` is the driver's error, when there was one."""

    def __init__(self, message: str, original: BaseException | None = None) -> None:
        super().__init__(message)
        self.original = original


class ConcurrencyError(StoreError):
    """An append's expected stream version did not match the stream's actual version."""

    def __init__(self, stream_id: str, expected: int, actual: int) -> None:
        self.stream_id = stream_id
        self.expected = expected
        self.actual = actual
        super().__init__(f"stream {stream_id!r}: expected version {expected}, actual version {actual}")


class StreamEnded(ConcurrencyError):
    """An append to a stream that has ended (`Event.ends_stream`), or one ending it twice; nothing was written.

    A stream ends with the append that carries its end event: no later append may add to it.
    `position` is where the end event is stored (None: it is in the refused append itself).
    """

    def __init__(self, stream_id: str, end_event: str, position: int | None, appended: str) -> None:
        self.stream_id = stream_id
        self.end_event = end_event
        self.position = position
        self.expected = self.actual = -1
        where = f"at position {position}" if position is not None else "earlier in the same append"
        StoreError.__init__(
            self,
            f"stream {stream_id!r} ended with {end_event} {where}: it accepts no further "
            f"{'event' if position is not None else 'end event'} ({appended} refused, nothing appended)",
        )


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
