"""The store contract on the replay's in-memory log (what a replayed mission writes to)."""

from __future__ import annotations

from orchestrator.replay.memlog import MemoryLog
from tests.store.contract import StoreContract


class TestMemoryLog(StoreContract):
    def make_store(self):
        return MemoryLog()
