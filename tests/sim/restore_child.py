"""Run by test_snapshot in a fresh interpreter: restore a lab snapshot, make the recorded calls, write the result.

Usage: python tests/sim/restore_child.py JOB.json OUT.json (JOB: the scenario's faults, the snapshot's
JSON text and the calls after it; OUT: the trace records and the final snapshot).
"""

import dataclasses
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from orchestrator.robot import ActionHandle
from sim.faults import Fault
from sim.scenario import load_scenario
from sim.statecodec import Reader
from tests.sim.snapkit import records, replay, restore


def handle(data):
    return ActionHandle(data["id"], data["robot"], data["action"], tuple(tuple(pair) for pair in data["args"]))


def main(job_path, out_path):
    job = json.loads(Path(job_path).read_text())
    faults = tuple(Fault.from_data(Reader(f)) for f in job["scenario_faults"])
    scenario = dataclasses.replace(load_scenario("lab"), faults=faults)
    adapter = restore(scenario, job["snapshot"])
    calls = []
    for kind, *rest in job["calls"]:
        if kind == "start":
            calls.append((kind, rest[0], rest[1], handle(rest[2])))
        elif kind in ("poll", "halt"):
            calls.append((kind, handle(rest[0])))
        else:
            calls.append((kind, *rest))
    replay(adapter, calls)
    out = {"records": records(adapter.fleet.trace), "snapshot": json.dumps(adapter.snapshot())}
    Path(out_path).write_text(json.dumps(out))


if __name__ == "__main__":
    main(*sys.argv[1:3])
