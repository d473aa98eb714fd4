"""World geometry: movables, people on scripted paths, robots as obstacles, injected walls, contact queries."""

import numpy as np
import pytest

from sim.gridmap import OccupancyGrid
from sim.world import World


class Body:
    def __init__(self, name, x, y, radius=0.3):
        self.name, self.pose, self.radius = name, (x, y, 0.0), radius


def empty_world(size=10.0, res=0.1):
    n = round(size / res)
    occ = np.zeros((n, n), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    return World(OccupancyGrid.from_array(occ, res))


def test_collision_reports_what_the_disc_touches():
    w = empty_world()
    w.add_movable("box", 5.0, 5.0, (1.0, 0.4))
    w.add_movable("bin", 2.0, 7.0, 0.25)
    w.add_robot(Body("r2", 7.0, 2.0))
    w.add_person("ann", [(3.0, 3.0)])
    assert w.collision(5.0, 5.0, 0.3, 0.0) == ("movable", "box")
    assert w.collision(5.75, 5.0, 0.3, 0.0) == ("movable", "box")  # 0.25 from the box's end
    assert w.collision(5.85, 5.0, 0.3, 0.0) is None
    assert w.collision(2.0, 7.5, 0.3, 0.0) == ("movable", "bin")
    assert w.collision(7.0, 2.55, 0.3, 0.0) == ("robot", "r2")
    assert w.collision(7.0, 2.55, 0.3, 0.0, exclude_robot="r2") is None
    assert w.collision(3.0, 3.5, 0.3, 0.0) == ("person", "ann")
    assert w.collision(0.2, 5.0, 0.3, 0.0) == ("fixed", "static map")
    assert w.collision(-1.0, 5.0, 0.3, 0.0) == ("fixed", "static map")  # off the map


def test_movables_can_be_moved_and_removed_and_bump_the_version():
    w = empty_world()
    w.add_movable("box", 5.0, 5.0, 0.3)
    v = w.version
    w.move_movable("box", 2.0, 2.0)
    assert w.collision(5.0, 5.0, 0.3, 0.0) is None
    assert w.collision(2.0, 2.4, 0.3, 0.0) == ("movable", "box")
    w.remove_movable("box")
    assert w.collision(2.0, 2.0, 0.3, 0.0) is None and w.version == v + 2
    with pytest.raises(KeyError, match="no movable object named 'box'"):
        w.move_movable("box", 1.0, 1.0)
    with pytest.raises(ValueError, match="size must be positive"):
        w.add_movable("flat", 1.0, 1.0, (0.0, 1.0))


def test_people_walk_their_waypoints_as_a_function_of_sim_time():
    w = empty_world()
    w.add_person("bob", [(1.0, 1.0), (5.0, 1.0, 0.5), (5.0, 3.0)], speed=2.0, start=10.0)
    bob = w.people["bob"]
    assert bob.position(0.0) == (1.0, 1.0)  # waiting for the start
    assert bob.position(11.0) == (3.0, 1.0)  # 2 m/s on the first leg
    assert bob.position(12.0) == (5.0, 1.0)
    assert bob.position(14.0) == (5.0, 2.0)  # 0.5 m/s on the second leg
    assert bob.position(100.0) == (5.0, 3.0)
    w.add_person("cy", [(1.0, 1.0), (3.0, 1.0)], speed=1.0, loop=True)
    assert w.people["cy"].position(5.0) == pytest.approx((2.0, 1.0))  # 4 s loop, 1 s in
    with pytest.raises(ValueError, match="speed of leg 0 must be positive"):
        w.add_person("dee", [(1.0, 1.0), (2.0, 1.0)], speed=0.0)


def test_obstacle_grid_paints_everything_but_the_excluded_robot():
    w = empty_world()
    w.add_movable("box", 5.0, 5.0, (1.0, 1.0))
    w.add_person("ann", [(2.0, 2.0), (2.0, 8.0)], speed=1.0)
    w.add_robot(Body("me", 8.0, 8.0))
    w.add_robot(Body("other", 8.0, 2.0))
    g = w.obstacle_grid(3.0, exclude_robot="me")
    assert not g.is_free(5.0, 5.0) and not g.is_free(8.0, 2.0)
    assert not g.is_free(2.0, 5.0) and g.is_free(2.0, 2.0)  # ann walked on
    assert g.is_free(8.0, 8.0)
    p = w.persistent_grid()
    assert not p.is_free(5.0, 5.0) and p.is_free(8.0, 2.0) and p.is_free(2.0, 5.0)


def test_injected_walls_change_the_static_map():
    w = empty_world()
    assert w.static.is_free(5.0, 5.0)
    w.close_region(4.0, 0.0, 4.2, 10.0)
    assert not w.static.is_free(4.1, 5.0)
    assert w.collision(4.3, 5.0, 0.3, 0.0) == ("fixed", "static map")
    w.set_static_rect(4.0, 0.0, 4.2, 10.0, occupied=False)
    assert w.static.is_free(4.1, 5.0)


def test_first_blocked_finds_the_earliest_point_and_ranks_kinds_at_a_tie():
    w = empty_world()
    w.add_robot(Body("r2", 6.0, 5.0))
    w.add_movable("box", 6.0, 5.0, 0.3)  # reaches exactly as far as the robot
    xs = np.linspace(1.0, 9.0, 81)
    ys = np.full_like(xs, 5.0)
    i, what = w.first_blocked(xs, ys, 0.3, 0.0)
    assert what == ("movable", "box") and xs[i] == pytest.approx(5.45, abs=0.06)
    assert w.first_blocked(xs[:30], ys[:30], 0.3, 0.0) is None


def test_planning_grid_is_the_obstacle_grid_inflated():
    w = empty_world()
    w.add_movable("box", 5.0, 5.0, (1.0, 1.0))
    w.add_movable("bin", 2.0, 8.0, 0.2)
    w.add_person("ann", [(2.0, 2.0)])
    w.add_robot(Body("other", 8.0, 2.0))
    g = w.planning_grid(0.0, 0.4)
    assert not g.is_free(5.85, 5.0) and g.is_free(5.95, 5.0)  # box edge 5.5 + 0.4
    assert not g.is_free(2.55, 8.0) and g.is_free(2.65, 8.0)  # bin 0.2 + 0.4
    assert not g.is_free(2.65, 2.0) and g.is_free(2.75, 2.0)  # person 0.3 + 0.4
    assert not g.is_free(8.65, 2.0)
    assert not g.is_free(0.45, 5.0) and g.is_free(0.65, 5.0)  # wall cell ends at 0.1
    still = w.planning_grid(0.0, 0.4, transient=False)
    assert still.is_free(2.0, 2.0) and still.is_free(8.0, 2.0) and not still.is_free(5.0, 5.0)
    assert w.planning_grid(0.0, 0.4, exclude_robot="other").is_free(8.0, 2.0)


def test_transient_near_is_a_conservative_precheck():
    w = empty_world()
    moving = Body("mover", 5.0, 5.0)
    moving.v = 1.0  # read when registered; robots publish later moves with robot_moved
    w.add_robot(moving)
    w.add_person("ann", [(2.0, 2.0)])
    assert w.transient_near(5.7, 5.0, 0.5, 0.0)
    assert not w.transient_near(8.0, 8.0, 0.5, 0.0)
    assert w.transient_near(6.5, 5.0, 0.5, 0.0, predict=1.0) and not w.transient_near(6.5, 5.0, 0.5, 0.0)
    assert not w.transient_near(5.7, 5.0, 0.5, 0.0, exclude_robot="mover")
    assert w.transient_near(2.5, 2.0, 0.3, 0.0)
