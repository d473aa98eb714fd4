"""Helpers for the snapshot tests: an adapter that logs every call and snapshots on the way, and a replayer.

`RecordingAdapter` is a SimAdapter whose calls into the fleet (start, poll, halt,
robot_state, advancing the clock) are logged, and which takes a snapshot (through a
JSON text round trip) every `every` seconds of sim time, splitting an advance there.
`replay` makes the same calls, from a snapshot's place in the log on, on a restored
adapter; so an original run and a restored one get exactly the same later calls.
"""

import json

from sim.adapter import SimAdapter
from sim.trace import TraceWriter


class RecordingAdapter(SimAdapter):
    def __init__(self, fleet, every):
        super().__init__(fleet)
        self.every = every
        self.calls = []
        self.snapshots = []  # (sim time, JSON text, index into calls, number of trace records)
        self._k = 1

    def start(self, action, args):
        handle = super().start(action, args)
        self.calls.append(("start", action, dict(args), handle))
        return handle

    def poll(self, handle):
        self.calls.append(("poll", handle))
        return super().poll(handle)

    def halt(self, handle):
        self.calls.append(("halt", handle))
        super().halt(handle)

    def robot_state(self, robot):
        self.calls.append(("robot_state", robot))
        return super().robot_state(robot)

    def advance(self, dt):
        if not dt >= 0:
            raise ValueError(f"advance needs dt >= 0, got {dt}")
        return self.run_until(self.fleet.now + dt)

    def run_until(self, t):
        while self._k * self.every <= t:
            at = self._k * self.every
            self._k += 1
            self.fleet.run_until(at)
            self.calls.append(("run_until", at))
            self.calls.append(("snapshot", len(self.snapshots)))
            text = json.dumps(self.snapshot())
            self.snapshots.append((at, text, len(self.calls), len(self.fleet.trace.records)))
        self.fleet.run_until(t)
        self.calls.append(("run_until", t))
        return self.fleet.now


def restore(scenario, text, grid=None):
    """A fresh adapter (with a fresh trace) restored from a snapshot's JSON text."""
    return SimAdapter.restore(scenario, json.loads(text), grid=grid, trace=TraceWriter())


def replay(adapter, calls, until_snapshot=None):
    """Make `calls` on `adapter`; stop at the ("snapshot", until_snapshot) mark. Start handles must match."""
    for call in calls:
        kind = call[0]
        if kind == "snapshot":
            if call[1] == until_snapshot:
                return
        elif kind == "start":
            handle = adapter.start(call[1], call[2])
            assert handle == call[3], (handle, call[3])
        elif kind == "poll":
            adapter.poll(call[1])
        elif kind == "halt":
            adapter.halt(call[1])
        elif kind == "robot_state":
            adapter.robot_state(call[1])
        elif kind == "run_until":
            adapter.run_until(call[1])
        else:
            raise AssertionError(f"unknown call {call!r}")
    assert until_snapshot is None, f"the log has no snapshot {until_snapshot}"


def records(trace, start=0, end=None):
    """Trace records as comparable tuples (time, kind, JSON of the data with exact floats)."""
    return [(r.t, r.kind, json.dumps(r.data, sort_keys=True)) for r in trace.records[start:end]]


def canonical(text):
    return json.dumps(json.loads(text), sort_keys=True)
