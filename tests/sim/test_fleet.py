import pytest

from orchestrator.robot import ActionStatus
from sim.adapter import SimAdapter
from sim.driver import OrderDriver
from sim.fleet import Fleet
from sim.warehouse import drop_locations, generate_warehouse, pick_locations
from tests.sim.simkit import lab_adapter, run_to_end

R = "idmind"


def test_waiting_and_docked_robots_cost_no_control_steps():
    adapter = lab_adapter()
    fleet = adapter.fleet
    adapter.advance(100.0)  # docked and idle
    assert fleet.control_steps == 0
    run_to_end(adapter, adapter.start("undock", {"r": R}))
    run_to_end(adapter, adapter.start("move_base", {"source": "dock", "destination": "warehouse_1", "r": R}))
    moved = fleet.control_steps
    assert moved > 50
    started = adapter.now()
    result = run_to_end(adapter, adapter.start("wait_until_loading", {"l": "warehouse_1", "o": "box_1", "r": R}))
    assert result.status is ActionStatus.SUCCESS and adapter.now() - started > 10.0
    assert fleet.control_steps == moved


def test_control_ticks_fall_on_multiples_of_dt_whenever_a_move_starts():
    adapter = lab_adapter(trace=True)
    run_to_end(adapter, adapter.start("undock", {"r": R}))
    adapter.advance(0.037)
    handle = adapter.start("move_base", {"source": "dock", "destination": "workstation_2", "r": R})
    assert run_to_end(adapter, handle).status is ActionStatus.SUCCESS
    (finished,) = [
        r for r in adapter.fleet.trace.records if r.kind == "action_finished" and r.data["action"] == "move_base"
    ]
    assert abs(finished.t * 10 - round(finished.t * 10)) < 1e-6


def test_a_new_action_preempts_the_running_one_of_the_same_robot():
    adapter = lab_adapter()
    run_to_end(adapter, adapter.start("undock", {"r": R}))
    first = adapter.start("move_base", {"source": "dock", "destination": "warehouse_2", "r": R})
    adapter.advance(3.0)
    second = adapter.start("move_base", {"source": "dock", "destination": "workstation_2", "r": R})
    assert adapter.poll(first).status is ActionStatus.HALTED and "preempted" in adapter.poll(first).detail
    assert run_to_end(adapter, second).status is ActionStatus.SUCCESS


def test_generated_warehouse_has_free_locations_and_bounds_its_fleet():
    grid, scenario = generate_warehouse(50)
    inflated = grid.inflated(0.4)
    assert all(inflated.is_free(loc.pose.x, loc.pose.y) for loc in scenario.locations.values())
    assert len(pick_locations(scenario)) == 36 and len(drop_locations(scenario)) == 22
    assert len(scenario.robots) == 50
    with pytest.raises(ValueError, match="1..50 robots"):
        generate_warehouse(51)


def _warehouse_run(seed):
    grid, scenario = generate_warehouse(3)
    fleet = Fleet(scenario, seed, grid=grid)
    driver = OrderDriver(
        SimAdapter(fleet), pick_locations(scenario), drop_locations(scenario), rate=3 / 120.0, seed=seed
    )
    stats = driver.run(400.0)
    return stats, fleet.inventory.counts(), fleet.control_steps


@pytest.mark.slow
def test_order_driver_delivers_continuous_orders_deterministically():
    stats, counts, steps = _warehouse_run(5)
    assert stats.arrived >= 5 and stats.delivered >= 3
    delivered_boxes = sum(c.get("box", 0) for loc, c in counts.items() if loc.startswith("drop_"))
    assert delivered_boxes == stats.delivered
    assert _warehouse_run(5) == (stats, counts, steps)


def _one_robot_run(faults, until=300.0, battery=1.0):
    import dataclasses

    grid, scenario = generate_warehouse(1)
    robots = tuple(dataclasses.replace(r, battery=battery) for r in scenario.robots)
    scenario = dataclasses.replace(scenario, faults=tuple(faults), robots=robots)
    fleet = Fleet(scenario, 2, grid=grid)
    driver = OrderDriver(SimAdapter(fleet), pick_locations(scenario), drop_locations(scenario), rate=1 / 60.0, seed=2)
    return driver.run(until)


def test_order_driver_recovers_a_lost_robot_and_retires_an_unreachable_one():
    from tests.sim.simkit import fault

    # Long enough for the seeded arrivals to bring orders after the fault (about one a minute).
    lost = _one_robot_run([fault(30.0, "drop_localisation", "amr_01")], until=450.0)
    assert lost.failures == {"LocalizationFailures": 1} and lost.delivered >= 1 and not lost.out_of_service
    cut_off = _one_robot_run([fault(30.0, "network_outage", "amr_01", duration=10_000.0)], until=600.0)
    assert cut_off.failures == {"NetworkOutage": 3} and cut_off.out_of_service == ["amr_01"]


def test_a_low_robot_charges_at_its_dock_before_taking_orders():
    waiting = _one_robot_run([], until=300.0, battery=0.3)
    assert waiting.arrived >= 2 and waiting.delivered == 0
    charged = _one_robot_run([], until=800.0, battery=0.3)  # 0.3 -> 0.5 takes 400 s on the dock
    assert charged.delivered >= 1


@pytest.mark.slow
def test_reserved_spots_are_never_shared_and_busy_spots_make_robots_wait():
    from sim.trace import TraceWriter

    grid, scenario = generate_warehouse(2)
    fleet = Fleet(scenario, 3, grid=grid, trace=TraceWriter())
    driver = OrderDriver(SimAdapter(fleet), ["pick_1_1w"], ["drop_s1"], rate=1 / 10.0, seed=3)
    stats = driver.run(400.0)
    assert stats.delivered >= 2 and stats.failures == {}
    moves = [
        (r.t, r.data["robot"], r.data["args"][1])
        for r in fleet.trace.records
        if r.kind == "action_started" and r.data["action"] == "move_base"
    ]
    for spot in ("pick_1_1w", "drop_s1"):
        # A robot holds a spot from heading for it until its next move (it leaves).
        spans = []
        for i, (t, robot, destination) in enumerate(moves):
            if destination == spot:
                leave = next((t2 for t2, r2, _ in moves[i + 1 :] if r2 == robot), fleet.now)
                spans.append((t, leave))
        assert len(spans) >= 2
        assert all(a[1] <= b[0] for a, b in zip(spans, spans[1:])), (spot, spans)  # one robot at a time
