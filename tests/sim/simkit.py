"""Helpers for the simulator tests: a lab adapter, lockstep polling, fault values."""

import dataclasses

from sim.adapter import SimAdapter
from sim.faults import Fault
from sim.fleet import Fleet
from sim.scenario import load_scenario
from sim.shapes import Rect
from sim.trace import TraceWriter


def lab_adapter(name="lab", seed=1, faults=(), trace=False, **changes):
    scenario = load_scenario(name)
    if faults or changes:
        scenario = dataclasses.replace(scenario, faults=tuple(faults), **changes)
    fleet = Fleet(scenario, seed, trace=TraceWriter() if trace else None)
    return SimAdapter(fleet)


def run_to_end(adapter, handle, limit=600.0, period=0.1):
    """Poll in lockstep like the mission engine until the action ends."""
    end = adapter.now() + limit
    while True:
        result = adapter.poll(handle)
        if result.done or adapter.now() >= end:
            return result
        adapter.advance(period)


def fault(at, type, target, **kw):
    if "rect" in kw:
        kw["rect"] = Rect(*kw["rect"])
    return Fault(at=at, type=type, target=target, **kw)
