"""An operator's answer to a robot's help request, written exactly once, on the mission's own stream.

The answer is appended to the mission's stream with the stream version its check
read (optimistic concurrency): of several answers sent at once one is written and
the others find the request answered when they check again (409); so does an answer
to a mission that ended meanwhile. A repeated request with the same Idempotency-Key
gets the first answer back (a command id), not a second one. Pure log work; the HTTP
route and the CLI call it.
"""

from __future__ import annotations

from dataclasses import dataclass

from orchestrator.errors import ConcurrencyError, OrchestratorError
from orchestrator.events import OperatorResponded
from orchestrator.store import EventStore, NewEvent, RecordedEvent
from orchestrator.vocabulary import END_EVENT_TYPES, mission_stream

#: Times an answer re-checks the request when the mission's stream moved under it (its worker ticked).
_ATTEMPTS = 50


class RequestNotFound(OrchestratorError):
    """No help request of that id in the log."""


class RequestClosed(OrchestratorError):
    """The request is answered already, or its mission has ended."""


@dataclass(frozen=True, slots=True)
class HelpRequestView:
    """A help request as its mission's stream tells it."""

    request_id: str
    mission_id: str
    options: tuple[str, ...]
    answered: bool
    mission_ended: bool


def request_state(records: list[RecordedEvent], request_id: str, mission_id: str) -> HelpRequestView | None:
    """The request `request_id` in the mission stream `records` (decode=False is enough), or None."""
    options: tuple[str, ...] | None = None
    answered = ended = False
    for r in records:
        if r.event_type == "HelpRequested" and r.payload.get("request_id") == request_id:
            options = tuple(r.payload.get("options", ()))
        elif r.event_type in ("OperatorResponded", "HelpTimedOut") and r.payload.get("request_id") == request_id:
            answered = True
        elif r.event_type in END_EVENT_TYPES:
            ended = True
    if options is None:
        return None
    return HelpRequestView(request_id, mission_id, options, answered, ended)


def answer_request(
    store: EventStore,
    mission_id: str,
    answer: OperatorResponded,
    *,
    idempotency_key: str | None = None,
) -> int:
    """Append `answer` to the mission's stream if its request is open; its position.

    Raises RequestNotFound, or RequestClosed when it is answered or the mission ended
    (a repeat with the same `idempotency_key` returns the first answer's position instead).
    """
    stream = mission_stream(mission_id)
    command_id = None if idempotency_key is None else f"answer:{answer.request_id}:{idempotency_key}"
    for _ in range(_ATTEMPTS):
        records = store.read_stream(stream, decode=False)
        view = request_state(records, answer.request_id, mission_id)
        if view is None:
            raise RequestNotFound(f"no help request {answer.request_id!r} in mission {mission_id!r}")
        if view.answered or view.mission_ended:
            if command_id is not None:
                mine = _answer_of(records, answer.request_id, command_id)
                if mine is not None:
                    return mine
            why = "is answered already" if view.answered else "belongs to a mission that has ended"
            raise RequestClosed(f"help request {answer.request_id!r} {why}")
        try:
            (position,) = store.append(stream, [NewEvent(answer)], len(records), command_id, correlation_id=None)
            return position
        except ConcurrencyError:
            continue  # the mission moved on (a tick): check the request again
    raise RequestClosed(f"help request {answer.request_id!r}: its mission kept changing; try again")


def _answer_of(records: list[RecordedEvent], request_id: str, command_id: str) -> int | None:
    for r in records:
        if r.event_type == "OperatorResponded" and r.payload.get("request_id") == request_id:
            return r.position if r.command_id == command_id else None
    return None


__all__ = ["HelpRequestView", "RequestClosed", "RequestNotFound", "answer_request", "request_state"]
