"""The discrete-event kernel: a sim clock, a priority queue of events, one seeded RNG per source.

Events are ordered by (sim_time, insertion sequence), so ties resolve in the
order they were scheduled. Nothing here reads the wall clock: paced mode takes
a clock and a sleeper from the caller (the CLI passes time.monotonic/time.sleep).
It is not a process or coroutine framework; callbacks are plain callables.
"""

from __future__ import annotations

import heapq
import math
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np


def stable_hash(name: str) -> int:
    """A 32-bit hash of `name` that is the same in every process (unlike `hash()`)."""
    return zlib.crc32(name.encode("utf-8"))


@dataclass(order=True, slots=True)
class EventHandle:
    """A scheduled callback; pass it to `Scheduler.cancel`."""

    at: float
    seq: int
    callback: Callable[..., Any] = field(compare=False)
    args: tuple[Any, ...] = field(compare=False, default=())
    cancelled: bool = field(compare=False, default=False)


class Scheduler:
    """Discrete-event scheduler with a sim clock and per-source RNGs derived from one seed."""

    def __init__(self, seed: int, start: float = 0.0) -> None:
        self.seed = int(seed)
        self.now = float(start)
        self._queue: list[EventHandle] = []
        self._seq = 0
        self._rngs: dict[str, np.random.Generator] = {}

    def schedule(self, at: float, callback: Callable[..., Any], *args: Any) -> EventHandle:
        """Run `callback(*args)` at sim time `at` (not earlier than now)."""
        at = float(at)
        if math.isnan(at) or at < self.now:
            raise ValueError(f"cannot schedule at t={at}: the clock is at {self.now}")
        handle = EventHandle(at, self._seq, callback, args)
        self._seq += 1
        heapq.heappush(self._queue, handle)
        return handle

    def schedule_in(self, delay: float, callback: Callable[..., Any], *args: Any) -> EventHandle:
        """Run `callback(*args)` `delay` seconds from now."""
        return self.schedule(self.now + delay, callback, *args)

    def cancel(self, handle: EventHandle) -> None:
        """Cancel a scheduled event; cancelling twice or after it ran is harmless."""
        handle.cancelled = True

    def peek(self) -> float | None:
        """Sim time of the next live event, or None when the queue is empty."""
        while self._queue and self._queue[0].cancelled:
            heapq.heappop(self._queue)
        return self._queue[0].at if self._queue else None

    def step(self) -> bool:
        """Advance the clock to the next event and run it; False when there is none."""
        if self.peek() is None:
            return False
        handle = heapq.heappop(self._queue)
        self.now = handle.at
        handle.callback(*handle.args)
        return True

    def run_until(self, t: float) -> None:
        """Run every event with time <= t, then set the clock to t."""
        while True:
            nxt = self.peek()
            if nxt is None or nxt > t:
                break
            self.step()
        if t > self.now:
            self.now = float(t)

    def rng(self, source: str) -> np.random.Generator:
        """The generator of `source` (e.g. "robot/r1"), seeded from the master seed and its name.

        Each source draws from its own stream, so adding draws in one source never
        shifts another's numbers.
        """
        gen = self._rngs.get(source)
        if gen is None:
            seq = np.random.SeedSequence([self.seed, stable_hash(source)])
            gen = self._rngs[source] = np.random.default_rng(seq)
        return gen

    def __len__(self) -> int:
        return sum(1 for h in self._queue if not h.cancelled)


class PacedRunner:
    """Runs a scheduler at `speed` times real time, using an injected clock and sleeper.

    `clock()` returns seconds on any monotonic scale; `sleep(s)` blocks for s
    seconds. Events still run in sim-time order; pacing only delays them.
    """

    def __init__(
        self,
        scheduler: Scheduler,
        speed: float,
        clock: Callable[[], float],
        sleep: Callable[[float], None],
    ) -> None:
        if not speed > 0:
            raise ValueError(f"speed must be positive, got {speed}")
        self.scheduler = scheduler
        self.speed = float(speed)
        self._clock = clock
        self._sleep = sleep

    def run_until(self, t: float) -> None:
        """Run events up to sim time t, sleeping so that sim time tracks speed x real time."""
        sched = self.scheduler
        wall0, sim0 = self._clock(), sched.now
        while True:
            nxt = sched.peek()
            target = t if nxt is None or nxt > t else nxt
            wait = (target - sim0) / self.speed - (self._clock() - wall0)
            if wait > 0:
                self._sleep(wait)
            if target == t and (nxt is None or nxt > t):
                sched.run_until(t)
                return
            sched.step()
