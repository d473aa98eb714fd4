"""`amrorch audit MISSION --format btlog -o FILE`: a recorded mission as a Groot2 FileLogger2 file."""

from __future__ import annotations

import re
import struct
import xml.etree.ElementTree as ET

from typer.testing import CliRunner

from orchestrator.bt.btlog import MAGIC, PROTOCOL
from orchestrator.cli import app
from orchestrator.events import TreeDispatched, TreeTicked
from orchestrator.store import open_store

runner = CliRunner()


def test_a_case_study_exports_every_recorded_transition(sqlite_url, tmp_path):
    ran = runner.invoke(app, ["mission", "case", "4.1", "--db", sqlite_url, "--mission", "c41"])
    assert ran.exit_code == 0, ran.output
    out = tmp_path / "c41.btlog"
    done = runner.invoke(app, ["audit", "c41", "--db", sqlite_url, "--format", "btlog", "-o", str(out)])
    assert done.exit_code == 0, done.output
    data = out.read_bytes()
    assert data[: len(MAGIC)] == MAGIC and data[len(MAGIC)] == PROTOCOL
    size = struct.unpack_from("<i", data, len(MAGIC) + 1)[0]
    xml = data[len(MAGIC) + 5 : len(MAGIC) + 5 + size].decode()
    root = ET.fromstring(xml)
    uids = {int(el.get("_uid")) for el in root.iter() if el.get("_uid")}
    assert sorted(uids) == list(range(1, len(uids) + 1))
    with open_store(sqlite_url) as store:
        events = [r.event for r in store.read_stream("mission-c41")]
    plans = [e for e in events if isinstance(e, TreeDispatched)]
    trees = root.findall("BehaviorTree")
    assert len(trees) == 1 + len(plans) >= 3  # case 4.1 replans: the main tree and two plans
    assert all(re.fullmatch(r"ExecutePlan::\d+/.+", t.get("_fullpath")) for t in trees[1:])
    body = data[len(MAGIC) + 5 + size + 8 :]
    assert len(body) % 9 == 0
    records = [body[i : i + 9] for i in range(0, len(body), 9)]
    assert len(records) == sum(len(e.transitions) for e in events if isinstance(e, TreeTicked))
    offsets = [int.from_bytes(r[:6], "little") for r in records]
    assert offsets == sorted(offsets) and offsets[-1] > 10_000_000  # sim time, microseconds
    assert {int.from_bytes(r[6:8], "little") for r in records} <= uids
    assert {r[8] for r in records} <= {0, 1, 2, 3}


def test_btlog_needs_an_output_file_of_that_kind(sqlite_url):
    assert runner.invoke(app, ["db", "upgrade", "--db", sqlite_url]).exit_code == 0  # a log, without mission nope
    bad = runner.invoke(app, ["audit", "c41", "--db", sqlite_url, "--format", "btlog"])
    assert bad.exit_code != 0 and "needs -o FILE ending in .btlog" in bad.output
    none = runner.invoke(app, ["audit", "nope", "--db", sqlite_url, "--format", "btlog", "-o", "x.btlog"])
    assert none.exit_code != 0 and "no recorded behavior-tree ticks for mission 'nope'" in none.output
