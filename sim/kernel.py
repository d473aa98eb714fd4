"""The discrete-event kernel: a sim clock, a priority queue of events, one seeded RNG per source.

Events are ordered by (sim_time, insertion sequence), so ties resolve in the
order they were scheduled. A queue entry is data: (time, sequence, handler name,
args), where the handler is a function its owner registered under that name and
the args are JSON values; so the whole scheduler (clock, queue, every RNG's state)
can be written out with `snapshot` and read back with `restore`. Nothing here reads
the wall clock: paced mode takes a clock and a sleeper from the caller (the CLI
passes time.monotonic/time.sleep). It is not a process or coroutine framework.
"""

from __future__ import annotations

import heapq
import math
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sim.statecodec import Reader, SnapshotError, check_data


def stable_hash(name: str) -> int:
    """A 32-bit hash of `name` that is the same in every process (unlike `hash()`)."""
    return zlib.crc32(name.encode("utf-8"))


@dataclass(order=True, slots=True)
class EventHandle:
    """A scheduled event: at `at`, call the handler registered as `handler` with `args`.

    Pass it to `Scheduler.cancel`; `seq` names it in a snapshot (`Scheduler.pending`).
    """

    at: float
    seq: int
    handler: str = field(compare=False)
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
        self._handlers: dict[str, Callable[..., Any]] = {}
        self._restored: dict[int, EventHandle] = {}
        self._seeded: dict[str, dict[str, Any]] = {}  # each generator's state before its first draw
        self._running: EventHandle | None = None  # the entry whose handler runs now

    def register(self, name: str, handler: Callable[..., Any]) -> None:
        """Make `name` dispatch to `handler` (e.g. "fleet:control_tick"); each name once."""
        if name in self._handlers:
            raise ValueError(f"an event handler named {name!r} is already registered")
        self._handlers[name] = handler

    def schedule(self, at: float, handler: str, *args: Any) -> EventHandle:
        """Call the handler registered as `handler` with `args` (JSON values) at sim time `at` (not before now)."""
        at = float(at)
        if math.isnan(at) or at < self.now:
            raise ValueError(f"cannot schedule at t={at}: the clock is at {self.now}")
        if handler not in self._handlers:
            raise ValueError(f"no event handler named {handler!r} is registered")
        check_data(args, f"args of {handler}")
        entry = EventHandle(at, self._seq, handler, args)
        self._seq += 1
        heapq.heappush(self._queue, entry)
        return entry

    def schedule_in(self, delay: float, handler: str, *args: Any) -> EventHandle:
        """Call `handler` with `args` `delay` seconds from now."""
        return self.schedule(self.now + delay, handler, *args)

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
        entry = heapq.heappop(self._queue)
        self.now = entry.at
        self._running = entry
        try:
            self._handlers[entry.handler](*entry.args)
        finally:
            self._running = None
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
            self._seeded[source] = gen.bit_generator.state
        return gen

    def __len__(self) -> int:
        return sum(1 for h in self._queue if not h.cancelled)

    def entries(self) -> list[EventHandle]:
        """The live queue entries in the order they will run."""
        return sorted(h for h in self._queue if not h.cancelled)

    # -- snapshots -----------------------------------------------------------------------

    def snapshot(self) -> dict[str, Any]:
        """Clock, sequence counter, the live queue entries and the state of every RNG that has drawn, as JSON data."""
        if self._running is not None:  # that entry is off the queue and half done: no state to go on from
            raise RuntimeError(f"a snapshot is taken between events, not inside the handler {self._running.handler!r}")
        live = self.entries()
        return {
            "seed": self.seed,
            "now": self.now,
            "seq": self._seq,
            "queue": [[h.at, h.seq, h.handler, list(h.args)] for h in live],
            # A generator that has not drawn yet is seeded again on restore, the same way.
            "rngs": {
                source: _rng_state(gen)
                for source, gen in self._rngs.items()
                if gen.bit_generator.state != self._seeded[source]
            },
        }

    def restore(self, state: Reader) -> None:
        """Load a `snapshot` into this scheduler, whose owners have registered their handlers.

        The generators handed out before (`rng`) keep their identity and take the stored
        state. SnapshotError names a field that is missing or wrong.
        """
        if state["seed"].int() != self.seed:
            raise state["seed"].error(f"is {state['seed'].value}, this scheduler was built with seed {self.seed}")
        self.now = state["now"].float()
        self._seq = state["seq"].int(min_value=0)
        queue = []
        for item in state["queue"].list():
            at, seq, handler, args = item.list(4)
            name = handler.str()
            if name not in self._handlers:
                raise handler.error(f"no event handler named {name!r} is registered")
            entry = EventHandle(at.float(), seq.int(min_value=0), name, tuple(a.value for a in args.list()))
            if entry.at < self.now:
                raise at.error(f"the entry is due at t={entry.at}, before the clock (t={self.now})")
            if entry.seq >= self._seq:
                raise seq.error(f"sequence number {entry.seq} was not handed out yet (the counter is at {self._seq})")
            queue.append(entry)
        heapq.heapify(queue)
        self._queue = queue
        self._restored = {entry.seq: entry for entry in queue}
        if len(self._restored) != len(queue):
            raise state["queue"].error("two entries have the same sequence number")
        for source, gen_state in state["rngs"].items():
            _load_rng_state(self.rng(source), gen_state)

    def pending(self, seq: int) -> EventHandle:
        """The live queue entry with sequence number `seq` (owners re-link their handles after `restore`)."""
        entry = self._restored.get(seq)
        if entry is not None and not entry.cancelled:
            return entry
        raise SnapshotError(f"snapshot: no pending event with sequence number {seq} in the scheduler's queue")


def _rng_state(gen: np.random.Generator) -> dict[str, Any]:
    state = gen.bit_generator.state
    inner = state["state"]
    return {
        "bit_generator": state["bit_generator"],
        "state": format(inner["state"], "x"),
        "inc": format(inner["inc"], "x"),
        "has_uint32": int(state["has_uint32"]),
        "uinteger": int(state["uinteger"]),
    }


def _load_rng_state(gen: np.random.Generator, r: Reader) -> None:
    kind = r["bit_generator"].str()
    own = gen.bit_generator.state["bit_generator"]
    if kind != own:
        raise r["bit_generator"].error(f"is {kind!r}, this numpy makes {own!r} generators")
    gen.bit_generator.state = {
        "bit_generator": kind,
        "state": {"state": r["state"].hex_int(), "inc": r["inc"].hex_int()},
        "has_uint32": r["has_uint32"].int(min_value=0),
        "uinteger": r["uinteger"].int(min_value=0),
    }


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
