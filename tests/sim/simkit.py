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


def niche_scenario(tmp_path, robots, east="workstation"):
    """Two rooms joined by a 1 m wide corridor (x 4..8, y 2.5..3.5) with a niche off it (x 5.5..6.5,
    y 3.5..4.8): robots cannot pass each other in the corridor, only where one stands in the niche.
    `robots` are (name, start location); `east` is the kind of the east room's `east` location (a
    robot starting at a dock is docked)."""
    import numpy as np

    from sim.gridmap import OccupancyGrid

    res = 0.05
    occ = np.zeros((round(6 / res), round(12 / res)), dtype=bool)
    occ[:4, :] = occ[-4:, :] = occ[:, :4] = occ[:, -4:] = True
    grid = OccupancyGrid.from_array(occ, res).with_rect(4.0, 0.0, 8.0, 2.5).with_rect(4.0, 3.5, 8.0, 6.0)
    grid.with_rect(5.5, 3.5, 6.5, 4.8, occupied=False).save(tmp_path / "map.yaml")
    listed = "\n".join(f"  - {{name: {name}, start: {start}}}" for name, start in robots)
    (tmp_path / "scenario.yaml").write_text(
        "name: niche\nmap: map.yaml\nduration: 300\npose_period: 0.5\nlocations:\n"
        "  west: {kind: waypoint, pose: [1.5, 3.0, 0.0]}\n"
        "  west_2: {kind: waypoint, pose: [1.5, 1.5, 0.0]}\n"
        f"  east: {{kind: {east}, pose: [10.5, 3.0, 0.0]}}\n"
        "  east_2: {kind: waypoint, pose: [10.5, 5.0, 0.0]}\n"
        "  lane: {kind: waypoint, pose: [6.0, 3.0, 0.0]}\n"
        f"robots:\n{listed}\n"
    )
    return load_scenario(str(tmp_path / "scenario.yaml"))
