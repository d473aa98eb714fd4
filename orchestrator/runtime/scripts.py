"""Inputs that arrive at set sim times, and responders that answer recorded events.

What the case studies, tests and what-if replays script instead of a person at a
terminal: a stock report at 0.1 s, a new order 0.1 s after the first failure.
The lockstep loop appends each input when its time comes, before the missions tick.
Pure data and a queue; it writes nothing itself.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass

from orchestrator.events import Event

_EPS = 1e-9


@dataclass(frozen=True, slots=True)
class ScheduledInput:
    """An input that arrives at sim time `at` on `stream_id` (a new order, a stock report, an answer)."""

    at: float
    stream_id: str
    event: Event


#: Reacts to a recorded event (and its sim time) with inputs to come (a scripted operator, a scripted order).
Responder = Callable[[Event, float], Iterable[ScheduledInput]]


class Script:
    """Scheduled inputs and responders, in the order they become due (stable for equal times)."""

    def __init__(self, inputs: Iterable[ScheduledInput] = (), responders: Iterable[Responder] = ()) -> None:
        self._queue = sorted(inputs, key=lambda i: i.at)
        self.responders = tuple(responders)

    def due(self, now: float) -> list[ScheduledInput]:
        """The inputs due by `now`, taken off the queue."""
        n = 0
        while n < len(self._queue) and self._queue[n].at <= now + _EPS:
            n += 1
        due, self._queue = self._queue[:n], self._queue[n:]
        return due

    def saw(self, event: Event, sim_time: float) -> None:
        """Let the responders react to an event that was just recorded."""
        added = [item for respond in self.responders for item in respond(event, sim_time)]
        if added:
            self._queue = sorted([*self._queue, *added], key=lambda i: i.at)

    @property
    def pending(self) -> int:
        return len(self._queue)


def on_first(event_type: type[Event], make: Callable[[Event, float], Iterable[ScheduledInput]]) -> Responder:
    """A responder that fires once, on the first recorded event of `event_type`."""
    fired: list[bool] = []

    def respond(event: Event, now: float) -> Iterable[ScheduledInput]:
        if fired or not isinstance(event, event_type):
            return ()
        fired.append(True)
        return tuple(make(event, now))

    return respond


__all__ = ["Responder", "ScheduledInput", "Script", "on_first"]
