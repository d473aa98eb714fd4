from pathlib import Path

from orchestrator.robot import ActionStatus
from sim.adapter import SimAdapter
from sim.fleet import Fleet
from sim.scenario import load_scenario
from tests.sim.simkit import fault, lab_adapter, run_to_end

R = "idmind"


def go(adapter, destination, source="dock"):
    return adapter.start("move_base", {"source": source, "destination": destination, "r": R})


def undocked(**kw):
    adapter = lab_adapter(**kw)
    assert run_to_end(adapter, adapter.start("undock", {"r": R})).status is ActionStatus.SUCCESS
    return adapter


def test_closed_corridor_leaves_no_path_to_warehouse_1_and_reopening_restores_it():
    adapter = undocked(
        faults=[
            fault(1.0, "close_corridor", "corridor_warehouse_1"),
            fault(10.0, "open_corridor", "corridor_warehouse_1"),
        ]
    )
    blocked = run_to_end(adapter, go(adapter, "warehouse_1"))
    assert (blocked.failure_kind, adapter.now() < 3.0) == ("PathPlanningProblem", True)
    assert run_to_end(adapter, go(adapter, "warehouse_2")).status is ActionStatus.SUCCESS  # elsewhere is fine
    adapter.run_until(max(adapter.now(), 10.0))
    assert run_to_end(adapter, go(adapter, "warehouse_1", "warehouse_2")).status is ActionStatus.SUCCESS


def test_case_4_2_wall_moved_while_driving_is_a_path_planning_problem():
    adapter = undocked(name="case_4_2")
    result = run_to_end(adapter, go(adapter, "warehouse_1"))
    assert result.failure_kind == "PathPlanningProblem"
    assert adapter.fleet.walls["cardboard_warehouse_1"].y0 == 3.0
    assert run_to_end(adapter, go(adapter, "warehouse_2")).status is ActionStatus.SUCCESS


def test_obstacle_placed_in_the_corridor_blocks_it():
    adapter = undocked(faults=[fault(0.0, "place_obstacle", "crate", rect=[7.2, 3.2, 8.8, 3.8])])
    assert run_to_end(adapter, go(adapter, "warehouse_1")).failure_kind == "PathPlanningProblem"


def test_emptied_shelf_means_object_not_found_and_is_traced():
    adapter = undocked(faults=[fault(3.0, "empty_shelf", "warehouse_1")], trace=True)
    run_to_end(adapter, go(adapter, "warehouse_1"))
    result = run_to_end(adapter, adapter.start("wait_until_loading", {"l": "warehouse_1", "o": "box_1", "r": R}))
    assert result.failure_kind == "ObjectNotFound"
    gone = [r.data for r in adapter.fleet.trace.records if r.kind == "inventory"]
    assert gone == [{"component": "box_1", "type": "box", "location": None, "previous": "warehouse_1"}]


def test_lost_localisation_fails_the_move_until_relocalised():
    adapter = undocked(faults=[fault(6.0, "drop_localisation", R)])
    assert run_to_end(adapter, go(adapter, "warehouse_2")).failure_kind == "LocalizationFailures"
    assert run_to_end(adapter, go(adapter, "warehouse_2")).failure_kind == "LocalizationFailures"
    assert run_to_end(adapter, adapter.relocalise(R)).status is ActionStatus.SUCCESS
    assert run_to_end(adapter, go(adapter, "warehouse_2")).status is ActionStatus.SUCCESS


def test_drained_battery_is_low_battery_not_a_mechanical_error():
    adapter = undocked(faults=[fault(5.0, "drain_battery", R, level=0.0)])
    result = run_to_end(adapter, go(adapter, "warehouse_2"))
    assert (result.failure_kind, result.detail) == ("LowBattery", "robot idmind: battery empty")
    # Starting a move on the empty battery is the same failure.
    assert run_to_end(adapter, go(adapter, "warehouse_2")).failure_kind == "LowBattery"


def test_absent_operator_leaves_the_robot_waiting_then_failing():
    adapter = undocked(faults=[fault(0.0, "operator_absent", "operator_warehouse_2")])
    run_to_end(adapter, go(adapter, "warehouse_2"))
    started = adapter.now()
    result = run_to_end(adapter, adapter.start("wait_until_loading", {"l": "warehouse_2", "o": "Cylinder", "r": R}))
    assert result.failure_kind == "HumanRobotInteractionFailures"
    assert adapter.now() - started >= 300.0  # the operator's default patience


def test_network_outage_fails_running_and_new_actions_until_it_ends():
    adapter = undocked(faults=[fault(5.0, "network_outage", R, duration=20.0)])
    moving = run_to_end(adapter, go(adapter, "warehouse_2"))
    assert moving.failure_kind == "NetworkOutage" and adapter.now() < 5.2  # seen on the next poll
    during = run_to_end(adapter, go(adapter, "warehouse_2"))
    assert during.failure_kind == "NetworkOutage"
    adapter.run_until(25.0)
    assert run_to_end(adapter, go(adapter, "warehouse_2")).status is ActionStatus.SUCCESS


def test_software_crash_needs_a_restart():
    adapter = undocked(faults=[fault(4.0, "software_crash", R)])
    assert run_to_end(adapter, go(adapter, "warehouse_2")).failure_kind == "SoftwareError"
    assert run_to_end(adapter, go(adapter, "warehouse_2")).failure_kind == "SoftwareError"
    assert run_to_end(adapter, adapter.restart_software(R)).status is ActionStatus.SUCCESS
    assert run_to_end(adapter, go(adapter, "warehouse_2")).status is ActionStatus.SUCCESS


def test_back_up_and_clear_reverses_along_the_heading():
    adapter = undocked()
    run_to_end(adapter, go(adapter, "warehouse_2"))
    x, y, _theta = adapter.fleet.robots[R].pose
    assert run_to_end(adapter, adapter.back_up_and_clear(R)).status is ActionStatus.SUCCESS
    bx, by, _ = adapter.fleet.robots[R].pose
    assert abs(((x - bx) ** 2 + (y - by) ** 2) ** 0.5 - 0.3) < 1e-9


def test_empty_shelf_written_in_a_scenario_yaml_empties_the_shelf(tmp_path):
    lab = Path(load_scenario("lab").file)
    case = tmp_path / "emptied.yaml"
    case.write_text(
        f"name: emptied\nbase: {lab}\nfaults:\n  - {{at: 3, type: empty_shelf, location: warehouse_1}}\n",
        encoding="utf-8",
    )
    adapter = SimAdapter(Fleet(load_scenario(case), 1))
    assert run_to_end(adapter, adapter.start("undock", {"r": R})).status is ActionStatus.SUCCESS
    run_to_end(adapter, go(adapter, "warehouse_1"))
    result = run_to_end(adapter, adapter.start("wait_until_loading", {"l": "warehouse_1", "o": "box_1", "r": R}))
    assert result.failure_kind == "ObjectNotFound"
