import pytest

from orchestrator.robot import (
    FAILURE_KINDS,
    ActionRejected,
    ActionResult,
    ActionStatus,
    RobotAdapter,
    SteppedAdapter,
)
from sim.adapter import SimAdapter
from tests.sim.adapter_contract import RobotAdapterContract
from tests.sim.simkit import lab_adapter, run_to_end

FIG_6 = [
    ("undock", {"r": "idmind"}),
    ("move_base", {"source": "dock", "destination": "warehouse_1", "r": "idmind"}),
    ("wait_until_loading", {"l": "warehouse_1", "o": "box_1", "r": "idmind"}),
    ("move_base", {"source": "warehouse_1", "destination": "workstation_1", "r": "idmind"}),
    ("wait_until_unload", {"l": "workstation_1", "o": "box_1", "r": "idmind"}),
    ("move_base", {"source": "workstation_1", "destination": "dock", "r": "idmind"}),
    ("dock", {"r": "idmind"}),
]


def test_sim_adapter_implements_the_protocols():
    adapter = lab_adapter()
    assert isinstance(adapter, RobotAdapter) and isinstance(adapter, SteppedAdapter)
    assert adapter.robots() == ("idmind",) and adapter.now() == 0.0


def test_plan_of_fig_6_runs_to_success_in_lockstep():
    adapter = lab_adapter()
    fleet = adapter.fleet
    for action, args in FIG_6:
        handle = adapter.start(action, args)
        assert adapter.poll(handle).status is ActionStatus.RUNNING
        result = run_to_end(adapter, handle)
        assert result.status is ActionStatus.SUCCESS, (action, result)
    assert fleet.inventory.holder_of("box_1") == "workstation_1"
    robot = fleet.robots["idmind"]
    assert robot.docked and abs(robot.pose[0]) < 0.1 and abs(robot.pose[1]) < 0.1
    assert 60.0 < adapter.now() < 400.0


def test_loading_reports_the_components_and_a_finished_handle_keeps_its_result():
    adapter = lab_adapter()
    run_to_end(adapter, adapter.start("undock", {"r": "idmind"}))
    run_to_end(adapter, adapter.start("move_base", {"source": "dock", "destination": "warehouse_1", "r": "idmind"}))
    handle = adapter.start("wait_until_loading", {"l": "warehouse_1", "o": "box_1", "r": "idmind"})
    result = run_to_end(adapter, handle)
    assert result.data["components"] == ["box_1"] and result.data["operator"] == "operator_warehouse_1"
    adapter.advance(50.0)
    assert adapter.poll(handle) == result


def test_case_4_1_loading_at_warehouse_1_is_object_not_found():
    adapter = lab_adapter("case_4_1")
    run_to_end(adapter, adapter.start("undock", {"r": "idmind"}))
    run_to_end(adapter, adapter.start("move_base", {"source": "dock", "destination": "warehouse_1", "r": "idmind"}))
    result = run_to_end(adapter, adapter.start("wait_until_loading", {"l": "warehouse_1", "o": "box_1", "r": "idmind"}))
    assert (result.status, result.failure_kind) == (ActionStatus.FAILURE, "ObjectNotFound")
    assert "warehouse_1" in result.detail


@pytest.mark.parametrize(
    "action, args, needle",
    [
        ("fly", {"r": "idmind"}, "unknown action 'fly'"),
        ("move_base", {"source": "dock", "r": "idmind"}, "missing argument 'destination'"),
        ("undock", {"r": "idmind", "speed": "3"}, "unknown argument 'speed'"),
        ("undock", {"r": "robby"}, "unknown robot 'robby'"),
        ("move_base", {"source": "dock", "destination": "mars", "r": "idmind"}, "unknown location 'mars'"),
        ("wait_until_loading", {"l": "warehouse_1", "o": "box_1", "r": "idmind", "quantity": "0"}, "quantity"),
    ],
)
def test_malformed_calls_are_rejected_with_what_was_wrong(action, args, needle):
    with pytest.raises(ActionRejected, match=needle):
        lab_adapter().start(action, args)


def test_halt_stops_the_robot_and_the_handle_reads_halted():
    adapter = lab_adapter()
    run_to_end(adapter, adapter.start("undock", {"r": "idmind"}))
    handle = adapter.start("move_base", {"source": "dock", "destination": "warehouse_2", "r": "idmind"})
    adapter.advance(5.0)
    adapter.halt(handle)
    pose = adapter.fleet.robots["idmind"].pose
    adapter.advance(5.0)
    result = adapter.poll(handle)
    assert (result.status, result.failure_kind) == (ActionStatus.HALTED, None)
    assert "halted" in result.detail
    assert adapter.fleet.robots["idmind"].pose == pose
    adapter.halt(handle)  # halting a finished action does nothing
    assert adapter.poll(handle) == result


def test_actions_refuse_the_wrong_robot_state():
    adapter = lab_adapter()
    docked = run_to_end(
        adapter, adapter.start("move_base", {"source": "dock", "destination": "warehouse_1", "r": "idmind"})
    )
    assert docked.failure_kind == "SoftwareError" and "undock first" in docked.detail
    far = run_to_end(
        adapter, adapter.start("wait_until_loading", {"l": "warehouse_2", "o": "cylinder_1", "r": "idmind"})
    )
    assert far.failure_kind == "SoftwareError" and "not at it" in far.detail
    run_to_end(adapter, adapter.start("undock", {"r": "idmind"}))
    run_to_end(adapter, adapter.start("move_base", {"source": "dock", "destination": "workstation_2", "r": "idmind"}))


def test_dock_away_from_the_station_drives_back_and_docks():
    """Fig. 6 docks right after unloading: the dock action returns to the station first."""
    adapter = lab_adapter()
    run_to_end(adapter, adapter.start("undock", {"r": "idmind"}))
    run_to_end(adapter, adapter.start("move_base", {"source": "dock", "destination": "workstation_2", "r": "idmind"}))
    t0 = adapter.now()
    docked = run_to_end(adapter, adapter.start("dock", {"r": "idmind"}))
    state = adapter.robot_state("idmind")
    assert docked.status is ActionStatus.SUCCESS, docked.detail
    assert state.docked and state.location == "dock"
    assert adapter.now() - t0 > 5.0  # 5 m back, then the docking time


def test_unknown_handle_is_rejected():
    adapter, other = lab_adapter(), lab_adapter()
    handle = other.start("undock", {"r": "idmind"})
    other.start("undock", {"r": "idmind"})
    with pytest.raises(ActionRejected, match="not issued by this adapter"):
        adapter.poll(handle)


def test_results_only_carry_taxonomy_failure_kinds():
    assert {"NetworkOutage", "LowBattery"} <= set(FAILURE_KINDS) and len(set(FAILURE_KINDS)) == 13
    with pytest.raises(ValueError, match="failure kind of the taxonomy"):
        ActionResult(ActionStatus.FAILURE, "Oops")
    with pytest.raises(ValueError, match="carries no failure kind"):
        ActionResult(ActionStatus.SUCCESS, "ObjectNotFound")


class TestSimAdapterContract(RobotAdapterContract):
    def make_adapter(self):
        return lab_adapter()

    def wait(self, adapter, seconds):
        adapter.advance(seconds)


def test_robot_state_reports_pose_battery_location_and_load():
    adapter = lab_adapter()
    state = adapter.robot_state("idmind")
    assert (state.x, state.y, state.docked, state.location, state.carrying) == (0.0, 0.0, True, "dock", ())
    for action, args in FIG_6[:3]:
        run_to_end(adapter, adapter.start(action, args))
    state = adapter.robot_state("idmind")
    assert state.location == "warehouse_1" and state.carrying == ("box_1",) and not state.docked
    assert 0.9 < state.battery < 1.0 and state.localised
    with pytest.raises(ActionRejected, match="unknown robot"):
        adapter.robot_state("robby")


def test_observations_are_handed_out_once_each_in_order():
    adapter = SimAdapter.from_scenario("case_4_1", seed=1)
    run_to_end(adapter, adapter.start("undock", {"r": "idmind"}))
    first = adapter.observations()
    assert first and {r.kind for r in first} == {"pose"}
    run_to_end(adapter, adapter.start("move_base", {"source": "dock", "destination": "workstation_2", "r": "idmind"}))
    run_to_end(adapter, adapter.start("wait_until_loading", {"l": "workstation_2", "o": "box_1", "r": "idmind"}))
    second = adapter.observations()
    assert second[0].t >= first[-1].t and [r.data["component"] for r in second if r.kind == "inventory"] == [
        "box_ws2_01"
    ]
    assert adapter.observations() == []
    with pytest.raises(ActionRejected, match="without a trace"):
        SimAdapter.from_scenario("lab", seed=1, trace=False).observations()
