"""The replay's in-memory log: positions, versions, command ids and reads as the event store gives them."""

from __future__ import annotations

import pytest

from orchestrator.errors import ConcurrencyError
from orchestrator.events import OperatorResponded
from orchestrator.replay.memlog import MemoryLog
from orchestrator.store import NewEvent


def _answer(n: int) -> OperatorResponded:
    return OperatorResponded(f"help-{n}", "reboot", "op")


def test_appends_number_positions_and_versions_and_reads_return_them():
    seen = []
    log = MemoryLog(lambda stream, items: seen.append((stream, [at for _, at in items])))
    assert log.append("world", [_answer(1), NewEvent(_answer(2), sim_time=2.0)], 0, sim_time=1.0) == [1, 2]
    assert log.append("mission-m1", [_answer(3)], -1, correlation_id="m1") == [3]
    assert log.append("world", [_answer(4)], 2, command_id="c1") == [4]
    assert log.append("world", [_answer(4)], 2, command_id="c1") == [4]  # the same command: not again
    assert seen == [("world", [1.0, 2.0]), ("mission-m1", [None]), ("world", [None])]
    assert [r.stream_version for r in log.read_stream("world")] == [1, 2, 3]
    assert [r.position for r in log.read_stream("world", 3)] == [4]
    assert log.read_stream("world", 4) == [] and log.read_stream("robot-r1") == []
    assert [r.position for r in log.read_all(2, 2)] == [2, 3]
    assert log.read_all()[2].correlation_id == "m1" and log.read_all()[1].payload["request_id"] == "help-2"
    with pytest.raises(ConcurrencyError, match="'world': expected version 1, actual version 3"):
        log.append("world", [_answer(5)], 1)
