"""Child-process bodies for the multi-process store tests (importable under spawn)."""

from __future__ import annotations

import random
import threading

from orchestrator.errors import ConcurrencyError
from orchestrator.store import open_store
from tests.store.contract import ping

SHARED_STREAMS = ("mission-shared-0", "mission-shared-1", "mission-shared-2")


def append_with_retries(url: str, worker: int, total: int, seed: int) -> int:
    """Append `total` events in small batches to shared streams; retry on ConcurrencyError."""
    rng = random.Random(seed)
    retries = 0
    written = 0
    with open_store(url, upgrade=False) as store:
        while written < total:
            stream = rng.choice(SHARED_STREAMS)
            size = min(total - written, rng.randint(1, 5))
            batch = [ping(worker * 1_000_000 + written + i, robot=f"w{worker}") for i in range(size)]
            while True:
                version = store.stream_version(stream)
                try:
                    store.append(stream, batch, version)
                    break
                except ConcurrencyError:
                    retries += 1
            written += size
    return retries


def append_batches_forever(url: str, batch_size: int) -> None:
    """Append whole batches with command ids until killed."""
    with open_store(url, upgrade=False) as store:
        n = 0
        while True:
            store.append(
                "mission-crash",
                [ping(n * batch_size + i) for i in range(batch_size)],
                -1,
                command_id=f"batch-{n}",
            )
            n += 1


def hold_leases_forever(url: str, holder: str, names: list[str], ready) -> None:
    """Take `names` for a minute's TTL with presence (as a worker does), signal `ready`, and idle until killed."""
    from orchestrator.runtime.claims import LeasedClaims

    with open_store(url, upgrade=False) as store:
        claims = LeasedClaims(store, ttl=60.0)
        taken = claims.take(holder, names, len(names))
        assert sorted(taken) == sorted(names), taken
        assert claims._presence.wait_held(10.0)
        ready.set()
        threading.Event().wait()
