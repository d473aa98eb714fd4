import pytest

from orchestrator.robot import ActionStatus
from sim.adapter import SimAdapter
from sim.driver import OrderDriver
from sim.fleet import Fleet
from sim.trace import TraceWriter
from sim.warehouse import drop_locations, generate_warehouse, pick_locations
from tests.sim.simkit import lab_adapter, niche_scenario, run_to_end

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


def niche_fleet(tmp_path, robots):
    """The niche corridor of `niche_scenario` (two rooms, a 1 m corridor, a niche off it), on an adapter."""
    return SimAdapter(Fleet(niche_scenario(tmp_path, robots), 1, trace=TraceWriter()))


def closest_approach(adapter, until, handles):
    """Advance until every handle's action ended (or `until`); the least distance between two robots on the way."""
    fleet = adapter.fleet
    names = sorted(fleet.robots)
    least = float("inf")
    while adapter.now() < until and not all(adapter.poll(h).done for h in handles):
        adapter.advance(0.1)
        poses = [fleet.robots[n].pose for n in names]
        for i in range(len(poses)):
            for j in range(i + 1, len(poses)):
                least = min(least, ((poses[i][0] - poses[j][0]) ** 2 + (poses[i][1] - poses[j][1]) ** 2) ** 0.5)
    return least


def test_a_robot_standing_idle_in_a_corridor_steps_into_a_niche_for_one_that_must_pass(tmp_path):
    adapter = niche_fleet(tmp_path, [("a", "lane"), ("b", "west")])
    fleet = adapter.fleet
    move = adapter.start("move_base", {"r": "b", "source": "west", "destination": "east"})
    least = closest_approach(adapter, 120.0, [move])
    result = adapter.poll(move)
    # Without stepping aside, b stands before a until its stuck timeout (30 s) fails the move.
    assert result.status is ActionStatus.SUCCESS, result
    (aside,) = [r for r in fleet.trace.records if r.kind == "step_aside"]
    assert aside.data["robot"] == "a" and aside.data["making_way_for"] == "b" and aside.t >= 5.0
    assert fleet.robots["a"].pose[1] >= 3.0 + 0.3 + 0.3 + 0.1  # clear of b's way along the corridor
    assert least >= 0.6  # never closer than the two radii
    assert not fleet.stepping_aside


def test_a_robot_held_for_its_destination_waits_where_it_stands_until_the_other_leaves(tmp_path):
    adapter = niche_fleet(tmp_path, [("a", "west"), ("b", "west_2")])
    fleet = adapter.fleet
    first = adapter.start("move_base", {"r": "a", "source": "west", "destination": "east"})
    adapter.advance(1.0)
    second = adapter.start("move_base", {"r": "b", "source": "west_2", "destination": "east"})
    assert fleet.held == {"b": fleet.jobs["b"]}
    held = [r.data for r in fleet.trace.records if r.kind == "spot_held"]
    assert held == [{"robot": "b", "location": "east", "holder": "a"}]
    start = fleet.robots["b"].pose
    while not adapter.poll(first).done:
        adapter.advance(0.1)
        assert fleet.robots["b"].pose == start  # b waits at west_2, not in the corridor
        assert fleet.waiting_for("b") == ("robot", "a", "east") and fleet.waiting_for("a") is None
    assert adapter.poll(first).status is ActionStatus.SUCCESS and "b" in fleet.held
    # a stands idle on the spot: after a while it steps aside, and b's move goes on.
    least = closest_approach(adapter, adapter.now() + 120.0, [second])
    assert adapter.poll(second).status is ActionStatus.SUCCESS
    (aside,) = [r for r in fleet.trace.records if r.kind == "step_aside"]
    assert aside.data == {"robot": "a", "to": aside.data["to"], "making_way_for": "b"}
    assert least >= 0.6 and not fleet.held
    assert fleet.waiting_for("b") is None


def test_a_robot_kept_from_progress_by_another_says_which(tmp_path):
    adapter = niche_fleet(tmp_path, [("a", "lane"), ("b", "west")])
    fleet = adapter.fleet
    adapter.start("move_base", {"r": "b", "source": "west", "destination": "east"})
    seen = set()
    while adapter.now() < 5.0:  # before a steps aside (after 5 s): b stands before it in the corridor
        adapter.advance(0.1)
        seen.add(fleet.waiting_for("b"))
    assert ("robot", "a", None) in seen and fleet.waiting_for("a") is None


def test_two_robots_held_for_each_others_spot_both_go(tmp_path):
    adapter = niche_fleet(tmp_path, [("a", "west"), ("b", "east")])
    one = adapter.start("move_base", {"r": "a", "source": "west", "destination": "east"})
    other = adapter.start("move_base", {"r": "b", "source": "east", "destination": "west"})
    assert "b" not in adapter.fleet.held  # a is driving away from west: it holds east, not west
    adapter.advance(0.5)
    assert adapter.fleet.jobs["a"].phase == "navigate"
    closest_approach(adapter, 200.0, [one, other])
    assert adapter.poll(one).done and adapter.poll(other).done


def test_robots_held_for_one_spot_get_it_in_the_order_they_asked_not_by_name(tmp_path):
    """z asks for east_2 first, b a second later; when a (standing on it) steps aside, z goes first. Taking
    held moves by name let the last names wait for ever while the others kept coming back (a 10-robot run
    aborted idmind, amr_09 and amr_10 on their sim time limit, in a move held for 30 minutes)."""
    adapter = niche_fleet(tmp_path, [("a", "east_2"), ("z", "east"), ("b", "west")])
    fleet = adapter.fleet
    first = adapter.start("move_base", {"r": "z", "source": "east", "destination": "east_2"})
    adapter.advance(1.0)
    second = adapter.start("move_base", {"r": "b", "source": "west", "destination": "east_2"})
    assert sorted(fleet.held) == ["b", "z"]
    while len(fleet.held) == 2:
        adapter.advance(0.1)
        assert adapter.now() < 60.0, "nobody was let go"
    assert list(fleet.held) == ["b"] and fleet.waiting_for("b") == ("robot", "z", "east_2")
    arrived: list[str] = []
    while len(arrived) < 2 and adapter.now() < 400.0:
        adapter.advance(0.1)
        arrived += [r for r, h in (("z", first), ("b", second)) if r not in arrived and adapter.poll(h).done]
    assert arrived == ["z", "b"]
    assert adapter.poll(first).status is ActionStatus.SUCCESS and adapter.poll(second).status is ActionStatus.SUCCESS
