"""Robots: reaching goals, failure kinds (no path, collisions, localisation, deadlock), battery, determinism."""

import math

import numpy as np
import pytest

from orchestrator.resources import data_path
from sim.gridmap import OccupancyGrid
from sim.robot import (
    COLLISION_FIXED,
    COLLISION_MOVABLE,
    LOCALIZATION,
    LOW_BATTERY,
    PATH_PLANNING,
    NavState,
    Robot,
    RobotParams,
    RobotStateError,
)
from sim.world import World

DT = 0.1


def room(width=12.0, height=8.0, res=0.05):
    occ = np.zeros((round(height / res), round(width / res)), dtype=bool)
    occ[:4, :] = occ[-4:, :] = occ[:, :4] = occ[:, -4:] = True
    return OccupancyGrid.from_array(occ, res)


def corridor_world():
    """Two 4 x 6 m rooms joined by a 1 m wide, 4 m long corridor (x 4..8, y 2.5..3.5)."""
    g = room(12.0, 6.0)
    g = g.with_rect(4.0, 0.0, 8.0, 2.5).with_rect(4.0, 3.5, 8.0, 6.0)
    return World(g)


def drive(robots, until=120.0, now=0.0, on_step=None):
    """Step every navigating robot until none is navigating; return the end time."""
    while any(r.navigating for r in robots) and now < until:
        if on_step:
            on_step(now)
        for r in robots:
            r.control_step(now, DT)
        now = round(now + DT, 10)
    return now


def test_robot_reaches_a_goal_and_drains_its_battery():
    w = World(room())
    params = RobotParams(drain_per_m=0.01, drain_per_s=0.001)
    r = Robot("r1", params, (1.0, 1.0, math.pi), w)
    assert r.start_navigation((10.0, 6.5), 0.0).state is NavState.RUNNING
    end = drive([r])
    assert r.status.state is NavState.ARRIVED
    assert math.dist(r.pose[:2], (10.0, 6.5)) < params.goal_tolerance
    assert 10.0 < r.odometer < 11.0  # the straight line is 10.3 m
    expected = 1.0 - 0.01 * r.odometer - 0.001 * end
    assert r.battery_at(end) == pytest.approx(expected, abs=0.002)
    assert not r.navigating and r.control_step(end, DT).state is NavState.ARRIVED


def test_a_goal_where_the_robot_already_is_is_reached_at_once():
    r = Robot("r1", RobotParams(), (3.0, 3.0, 1.0), World(room()))
    assert r.start_navigation((3.02, 3.0), 0.0).state is NavState.ARRIVED and r.pose == (3.0, 3.0, 1.0)


def test_goal_walled_off_fails_with_path_planning_problem():
    w = World(room())
    w.close_region(8.0, 0.0, 8.2, 8.0)
    r = Robot("r1", RobotParams(), (1.0, 1.0, 0.0), w)
    status = r.start_navigation((10.0, 4.0), 0.0)
    assert status.state is NavState.FAILED and status.failure_kind == PATH_PLANNING
    assert "no path" in status.detail


def test_corridor_closed_while_driving_fails_with_path_planning_problem():
    w = corridor_world()
    r = Robot("r1", RobotParams(), (1.0, 3.0, 0.0), w)
    r.start_navigation((11.0, 3.0), 0.0)

    def close(now):
        if now == 2.0:
            w.close_region(6.0, 2.4, 6.2, 3.6)

    drive([r], on_step=close)
    assert r.status.failure_kind == PATH_PLANNING and r.pose[0] < 6.0 - r.radius


def test_box_dropped_onto_a_moving_robot_is_a_collision_with_a_movable_object():
    w = World(room())
    r = Robot("r1", RobotParams(), (1.0, 4.0, 0.0), w)
    r.start_navigation((11.0, 4.0), 0.0)

    def drop(now):
        if r.v > 0.9 and "box" not in w.movables:
            x, y, th = r.pose  # no room to stop: 0.4 m ahead at ~1 m/s
            w.add_movable("box", x + 0.65 * math.cos(th), y + 0.65 * math.sin(th), (0.5, 0.5))

    drive([r], on_step=drop)
    assert r.status.state is NavState.FAILED and r.status.failure_kind == COLLISION_MOVABLE
    assert "box" in r.status.detail


def test_box_placed_on_the_path_ahead_makes_the_robot_stop_and_go_around():
    w = World(room())
    r = Robot("r1", RobotParams(), (1.0, 4.0, 0.0), w)
    r.start_navigation((11.0, 4.0), 0.0)
    w.add_movable("box", 6.0, 4.0, (1.0, 1.0))
    seen = []
    drive([r], on_step=lambda now: seen.append(r.pose))
    assert r.status.state is NavState.ARRIVED
    ys = np.array([p[1] for p in seen if 5.4 < p[0] < 6.6])
    assert ys.size and np.all(np.abs(ys - 4.0) > 0.5 + r.radius)  # drove round it


def test_person_stepping_into_the_path_makes_the_robot_stop_then_get_past():
    w = World(room())
    w.add_person("ann", [(6.0, 5.5), (6.0, 2.5)], speed=0.4, start=2.0)
    r = Robot("r1", RobotParams(), (1.0, 4.0, 0.0), w)
    r.start_navigation((11.0, 4.0), 0.0)
    speeds = []
    drive([r], on_step=lambda now: speeds.append((r.pose[0], r.v)))
    assert r.status.state is NavState.ARRIVED
    assert any(2.0 < x < 6.0 and v == 0.0 for x, v in speeds)  # it stopped for her
    assert r.odometer < 10.0 + 2.0


def test_two_robots_facing_each_other_in_a_narrow_corridor_time_out():
    w = corridor_world()
    params = RobotParams(stuck_timeout=10.0)
    a = Robot("a", params, (1.0, 3.0, 0.0), w)
    b = Robot("b", params, (11.0, 3.0, math.pi), w)
    a.start_navigation((11.0, 3.0), 0.0)
    b.start_navigation((1.0, 3.0), 0.0)
    end = drive([a, b], until=200.0)
    assert end < 60.0
    for r, other in ((a, b), (b, a)):
        assert r.status.failure_kind == PATH_PLANNING
        assert f"blocked by robot {other.name} for" in r.status.detail


def test_localisation_loss_fails_navigation():
    w = World(room())
    r = Robot("r1", RobotParams(), (1.0, 4.0, 0.0), w)
    r.start_navigation((11.0, 4.0), 0.0)
    drive([r], until=3.0)
    r.lose_localisation()
    status = r.control_step(3.0, DT)
    assert status.failure_kind == LOCALIZATION and r.v == 0.0
    assert r.start_navigation((11.0, 4.0), 4.0).failure_kind == LOCALIZATION
    r.relocalise()
    assert r.start_navigation((11.0, 4.0), 5.0).state is NavState.RUNNING


def test_navigating_while_docked_is_refused_and_docking_charges():
    w = World(room())
    r = Robot("r1", RobotParams(drain_per_s=0.001, charge_per_s=0.01), (1.0, 4.0, 0.0), w)
    assert r.battery_at(100.0) == pytest.approx(0.9)
    r.dock(100.0)
    with pytest.raises(RobotStateError, match="docked"):
        r.start_navigation((5.0, 4.0), 100.0)
    assert r.battery_at(105.0) == pytest.approx(0.95)
    r.drain(0.5, 105.0)
    assert r.battery == pytest.approx(0.45)


def test_cancel_stops_at_once():
    w = World(room())
    r = Robot("r1", RobotParams(), (1.0, 4.0, 0.0), w)
    r.start_navigation((11.0, 4.0), 0.0)
    drive([r], until=3.0)
    r.cancel_navigation()
    assert not r.navigating and r.v == 0.0 and r.status.state is NavState.IDLE


def test_same_run_twice_gives_byte_identical_trajectories():
    def trajectory():
        w = World(OccupancyGrid.load(data_path("domains", "lab", "map.yaml")))
        w.add_person("ann", [(6.0, -4.0), (6.0, 4.0)], speed=0.8, start=3.0)
        a = Robot("a", RobotParams(), (0.0, 0.0, 0.0), w)
        b = Robot("b", RobotParams(), (8.0, -6.0, math.pi / 2), w)
        a.start_navigation((8.0, -6.0), 0.0)
        b.start_navigation((4.0, 3.0), 0.0)
        poses = []
        drive([a, b], on_step=lambda now: poses.append(a.pose + b.pose))
        assert a.status.state is NavState.ARRIVED and b.status.state is NavState.ARRIVED
        return np.array(poses)

    first, second = trajectory(), trajectory()
    assert first.tobytes() == second.tobytes()


def test_a_robot_waiting_for_a_parked_robots_spot_gets_it_when_that_one_drives_past():
    w = World(room())
    parked = Robot("a", RobotParams(), (10.0, 4.0, math.pi), w)
    arriving = Robot("b", RobotParams(), (2.0, 4.0, 0.0), w)
    arriving.start_navigation((10.0, 4.0), 0.0)
    drive([arriving], until=12.0)
    assert arriving.navigating and arriving.mode == "wait" and arriving.v == 0.0
    assert w.bodies.v[w.bodies.slot["b"]] == 0.0  # others see it standing still
    parked.start_navigation((2.0, 4.0), 12.0)
    drive([parked, arriving], now=12.0, until=120.0)
    assert parked.status.state is NavState.ARRIVED and arriving.status.state is NavState.ARRIVED


def test_wall_injected_onto_the_robot_is_a_collision_with_a_fixed_object():
    w = World(room())
    r = Robot("r1", RobotParams(), (1.0, 4.0, 0.0), w)
    r.start_navigation((11.0, 4.0), 0.0)
    drive([r], until=3.0)
    x, y, _ = r.pose
    w.set_static_rect(x - 0.1, y - 1.0, x + 0.1, y + 1.0)
    status = r.control_step(3.0, DT)
    assert status.failure_kind == COLLISION_FIXED and "static map" in status.detail


def test_battery_running_out_while_driving_fails_the_navigation():
    w = World(room())
    r = Robot("r1", RobotParams(drain_per_m=0.2), (1.0, 4.0, 0.0), w)
    r.start_navigation((11.0, 4.0), 0.0)
    drive([r])
    assert r.status.failure_kind == LOW_BATTERY and "battery empty" in r.status.detail
    assert 4.5 < r.odometer < 5.5 and r.v == 0.0


@pytest.mark.parametrize(
    "field, value", [("v_max", 0.0), ("radius", -0.3), ("drain_per_m", -1.0), ("stuck_timeout", float("nan"))]
)
def test_bad_robot_parameters_name_the_field(field, value):
    with pytest.raises(ValueError, match=rf"RobotParams\.{field} must be"):
        RobotParams(**{field: value})
