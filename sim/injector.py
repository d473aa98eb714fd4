"""Fault injection: make a scheduled fault of the scenario happen in a running fleet.

One function, `inject(fleet, fault)`, edits the world (walls, corridors, movable
obstacles), the inventory, a robot (localisation, battery, software, network
link) or an operator, and traces the fault. Parsing the schedule is `sim.faults`'s job.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from orchestrator.robot import NETWORK_OUTAGE, SOFTWARE_ERROR
from sim.faults import Fault

if TYPE_CHECKING:
    from sim.fleet import Fleet


def inject(fleet: Fleet, fault: Fault) -> None:
    """Make `fault` happen in `fleet` now and trace it."""
    data = {"type": fault.type, "target": fault.target}
    if fault.rect is not None:
        data["rect"] = fault.rect.as_list()
    if fault.duration is not None:
        data["duration"] = fault.duration
    if fault.level is not None:
        data["level"] = fault.level
    fleet.record("fault", **data)
    r = fault.rect
    if fault.type == "close_corridor":
        c = fleet.scenario.corridors[fault.target]
        fleet.world.close_region(c.x0, c.y0, c.x1, c.y1)
    elif fault.type == "open_corridor":
        c = fleet.scenario.corridors[fault.target]
        fleet.world.set_static_rect(c.x0, c.y0, c.x1, c.y1, False)
    elif fault.type == "move_wall":
        old = fleet.walls[fault.target]
        fleet.world.set_static_rect(old.x0, old.y0, old.x1, old.y1, False)
        fleet.world.set_static_rect(r.x0, r.y0, r.x1, r.y1, True)
        fleet.walls[fault.target] = r
    elif fault.type == "place_obstacle":
        if fault.target in fleet.world.movables:
            fleet.world.remove_movable(fault.target)
        fleet.place_obstacle(fault.target, r)
    elif fault.type == "remove_obstacle":
        if fault.target in fleet.world.movables:
            fleet.world.remove_movable(fault.target)
    elif fault.type == "empty_shelf":
        for change in fleet.inventory.empty(fault.target, fault.component_type):
            fleet.record_change(change)
    elif fault.type == "drop_localisation":
        fleet.robots[fault.target].lose_localisation()
    elif fault.type == "drain_battery":
        robot = fleet.robots[fault.target]
        robot.drain(max(0.0, robot.battery_at(fleet.now) - fault.level), fleet.now)
    elif fault.type == "software_crash":
        fleet.software_failed.add(fault.target)
        fleet.fail_running(fault.target, SOFTWARE_ERROR, "navigation software crashed")
    elif fault.type == "operator_absent":
        operator = fleet.operator_by_name[fault.target]
        operator.leave(fault.duration)
    elif fault.type == "network_outage":
        until = fleet.now + fault.duration
        fleet.network_down_until[fault.target] = max(until, fleet.network_down_until.get(fault.target, until))
        fleet.fail_running(fault.target, NETWORK_OUTAGE, f"link to {fault.target} lost for {fault.duration:g} s")
    else:  # parse_faults admits only the types above
        raise AssertionError(f"unhandled fault type {fault.type}")
