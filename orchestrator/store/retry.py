"""Retrying a store operation while the database is away: bounded exponential backoff with jitter.

`retry_unavailable(operation, what=...)` calls `operation()` and, when it raises
`StoreUnavailable`, waits and calls it again, up to `Backoff.attempts` calls in all; any other
error, and the last StoreUnavailable, go to the caller. Wrap only operations that are safe to
repeat, because an error during a commit leaves the caller not knowing whether it committed:

- reads (`read_all`, `read_stream`, `stream_version`, `last_position`, ...) are;
- `append` and `append_batch` with a `command_id` are: the store looks the command id up inside
  the append's transaction, so a repeat of an append that did commit returns the first call's
  positions and writes nothing;
- an append without a command id is not: repeated after a commit whose answer was lost, it
  writes its events twice (ANY_VERSION) or fails with a ConcurrencyError against itself;
- lease renewals and releases are (they set, not add); an acquisition is too, for the same holder.

The jitter comes from a seeded generator: it only shapes waiting, never a decision. Every retry
is logged (structlog, `store.retry`) and counted in `RETRIES`, which the metrics endpoint reads.
"""

from __future__ import annotations

import random
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TypeVar

from orchestrator.errors import StoreUnavailable
from orchestrator.log import get_logger

T = TypeVar("T")


def _log():  # looked up per use: retries are rare, and the configuration may change meanwhile
    return get_logger("store.retry")


@dataclass(frozen=True, slots=True)
class Backoff:
    """How long to keep trying: `attempts` calls in all, waits growing from `initial` by
    `multiplier` up to `maximum` seconds, each shortened by up to `jitter` of itself."""

    attempts: int = 10
    initial: float = 0.05
    maximum: float = 5.0
    multiplier: float = 2.0
    jitter: float = 0.5
    seed: int = 0

    def __post_init__(self) -> None:
        if self.attempts < 1:
            raise ValueError(f"attempts must be at least 1, not {self.attempts}")
        if not (0 <= self.initial <= self.maximum) or self.multiplier < 1 or not (0 <= self.jitter <= 1):
            raise ValueError("need 0 <= initial <= maximum, multiplier >= 1 and 0 <= jitter <= 1")

    def delays(self) -> list[float]:
        """The waits between the calls (attempts - 1 of them), jittered from this policy's seed."""
        rng = random.Random(self.seed)
        out, delay = [], self.initial
        for _ in range(self.attempts - 1):
            out.append(delay * (1 - self.jitter * rng.random()))
            delay = min(self.maximum, delay * self.multiplier)
        return out

    @property
    def budget(self) -> float:
        """The longest this policy waits in all (without jitter)."""
        total, delay = 0.0, self.initial
        for _ in range(self.attempts - 1):
            total += delay
            delay = min(self.maximum, delay * self.multiplier)
        return total


#: Rides out about half a minute of outage (0.05 s doubling to 5 s, ten calls).
DEFAULT_BACKOFF = Backoff()


class RetryCounter:
    """Thread-safe counts of retries and of operations given up, by operation name."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._retries: dict[str, int] = {}
        self._given_up: dict[str, int] = {}

    def retried(self, what: str) -> None:
        with self._lock:
            self._retries[what] = self._retries.get(what, 0) + 1

    def gave_up(self, what: str) -> None:
        with self._lock:
            self._given_up[what] = self._given_up.get(what, 0) + 1

    @property
    def total(self) -> int:
        with self._lock:
            return sum(self._retries.values())

    def snapshot(self) -> tuple[dict[str, int], dict[str, int]]:
        """(retries by operation, operations given up by operation), sorted by name."""
        with self._lock:
            return dict(sorted(self._retries.items())), dict(sorted(self._given_up.items()))


#: Process-wide counts (`amrorch_store_retries_total` on /metrics).
RETRIES = RetryCounter()


def retry_unavailable(
    operation: Callable[[], T],
    *,
    what: str,
    backoff: Backoff = DEFAULT_BACKOFF,
    sleep: Callable[[float], object] = time.sleep,
    counter: RetryCounter = RETRIES,
    stop: threading.Event | None = None,
) -> T:
    """`operation()`, called again after a wait while it raises StoreUnavailable (see module docstring).

    `what` names the operation in logs and counts. `stop`, when set, ends the waiting early: the
    last StoreUnavailable is raised at once (a worker shutting down does not sit out the backoff).
    """
    delays = backoff.delays()
    for attempt in range(backoff.attempts):
        try:
            return operation()
        except StoreUnavailable as exc:
            if attempt == len(delays) or (stop is not None and stop.is_set()):
                counter.gave_up(what)
                _log().warning("store.retry.gave_up", operation=what, attempts=attempt + 1, error=str(exc))
                raise
            delay = delays[attempt]
            counter.retried(what)
            _log().info("store.retry", operation=what, attempt=attempt + 1, wait_s=round(delay, 3), error=str(exc))
            if stop is not None:
                if stop.wait(delay):
                    counter.gave_up(what)
                    raise
            else:
                sleep(delay)
    raise AssertionError("unreachable")  # pragma: no cover - the loop returns or raises


def ride_out(
    operation: Callable[[], T],
    *,
    what: str,
    stop: threading.Event,
    backoff: Backoff = DEFAULT_BACKOFF,
    counter: RetryCounter = RETRIES,
) -> T | None:
    """`operation()` for a long-running follower (a read model, a projection): while it raises
    StoreUnavailable it is called again, waits growing to `backoff.maximum` and staying there, for as
    long as the outage lasts; None once `stop` is set. It resumes where `operation` itself says."""
    delays = backoff.delays() or [backoff.maximum]
    attempt = 0
    while not stop.is_set():
        try:
            return operation()
        except StoreUnavailable as exc:
            delay = delays[min(attempt, len(delays) - 1)]
            attempt += 1
            counter.retried(what)
            _log().warning("store.unavailable", operation=what, attempt=attempt, wait_s=round(delay, 3), error=str(exc))
            stop.wait(delay)
    return None


__all__ = ["DEFAULT_BACKOFF", "RETRIES", "Backoff", "RetryCounter", "retry_unavailable", "ride_out"]
