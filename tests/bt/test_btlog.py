"""The .btlog writer gives the bytes BehaviorTree.CPP 4.10's FileLogger2 writes for the same tree and transitions."""

from __future__ import annotations

import struct
from pathlib import Path

import pytest

from orchestrator.bt import SUCCESS, Blackboard, InputPort, Registry, Status, load_tree
from orchestrator.bt.btlog import MAGIC, LogRecord, TreeXml, encode
from orchestrator.bt.testing import ManualClock

HERE = Path(__file__).parent / "filelogger2"


def _registry() -> Registry:
    reg = Registry()
    reg.register_condition("PlanFeasible", lambda n: True)
    reg.register_action("Planning", lambda n: SUCCESS)
    reg.register_action("move_base", lambda n: SUCCESS, ports=[InputPort("destination")])
    return reg


def _recorded_run() -> tuple[TreeXml, list[LogRecord]]:
    reg = _registry()
    clock = ManualClock()
    tree = load_tree(
        (HERE / "tree.xml").read_text(), reg, clock=clock, blackboard=Blackboard({"goal": "dock", "replans": 1})
    )
    numbered = TreeXml(tree, reg)
    records = []
    for _ in range(8):
        for path, _before, after in tree.tick():
            records.append(LogRecord(round(clock.now * 1e6), numbered.uids[path], Status[after]))
        clock.advance(0.1)
    return numbered, records


def _first_timestamp(data: bytes) -> int:
    size = struct.unpack_from("<i", data, len(MAGIC) + 1)[0]
    return struct.unpack_from("<q", data, len(MAGIC) + 5 + size)[0]


def test_btlog_equals_filelogger2_byte_for_byte():
    reference = (HERE / "reference.btlog").read_bytes()
    numbered, records = _recorded_run()
    ours = encode(numbered.xml(), _first_timestamp(reference), records)
    assert len(records) > 100
    assert ours[: len(ours) - 9 * len(records)] == reference[: len(reference) - 9 * len(records)]  # header + XML
    assert ours == reference


def test_uids_follow_btcpp_creation_order_through_subtrees():
    numbered, _ = _recorded_run()
    uids = numbered.uids
    assert uids["MainTree/Mission"] == 1
    assert uids["MainTree/Mission/RecoveryNode/Execute"] == 8
    assert uids["MainTree/Mission/RecoveryNode/Execute/ReactiveSequence/still feasible%2Fnow"] == 10
    assert uids["MainTree/Mission/RecoveryNode/Sleep"] == 18  # after the subtrees' nodes, as in BT.CPP
    assert sorted(uids.values()) == list(range(1, len(uids) + 1))


def test_records_outside_the_format_are_refused():
    with pytest.raises(ValueError, match="6-byte"):
        encode("<root/>", 0, [LogRecord(1 << 48, 1, Status.RUNNING)])
    with pytest.raises(ValueError, match="uid"):
        encode("<root/>", 0, [LogRecord(0, 0, Status.RUNNING)])
