"""Cached Dijkstra trees: same path costs as A*, reuse per goal, unreachable starts, invalidation."""

import math

import numpy as np

from sim.gridmap import OccupancyGrid
from sim.navfield import NavFieldCache
from sim.pathplan import astar_grid
from sim.world import World


def maze(seed=2):
    rng = np.random.default_rng(seed)
    occ = rng.random((40, 50)) < 0.22
    occ[0, 0] = occ[39, 49] = occ[20, 25] = False
    return occ


def cell_cost(cells):
    return sum(math.dist(a, b) for a, b in zip(cells, cells[1:]))


def test_tree_paths_cost_the_same_as_astar():
    occ = maze()
    grid = OccupancyGrid.from_array(occ, 1.0)
    cache = NavFieldCache(grid)
    goal = (20, 25)
    tree = cache._tree(goal[0] * 50 + goal[1])
    for start in [(0, 0), (39, 49), (5, 30)]:
        if occ[start]:
            continue
        astar = astar_grid(occ, start, goal)
        n, cells = start[0] * 50 + start[1], []
        while n >= 0:
            cells.append(divmod(n, 50))
            n = -1 if n == goal[0] * 50 + goal[1] else int(tree[n])
        if astar is None:
            assert cells[-1] != goal
        else:
            assert cells[-1] == goal and math.isclose(cell_cost(cells), cell_cost(astar))


def test_path_is_world_points_and_none_when_unreachable():
    occ = np.zeros((20, 20), dtype=bool)
    occ[:, 10] = True
    grid = OccupancyGrid.from_array(occ, 0.5)
    cache = NavFieldCache(grid)
    assert cache.path((1.0, 1.0), (1.0, 9.0)) == [(1.0, 1.0), (1.0, 9.0)]
    assert cache.path((1.0, 1.0), (9.0, 1.0)) is None
    assert len(cache._fields) == 2  # one tree per goal asked for


def test_world_drops_trees_when_the_geometry_changes():
    occ = np.zeros((40, 40), dtype=bool)
    w = World(OccupancyGrid.from_array(occ, 0.25))
    assert w.persistent_path((1.0, 5.0), (9.0, 5.0), 0.3) is not None
    w.close_region(5.0, 0.0, 5.25, 10.0)
    assert w.persistent_path((1.0, 5.0), (9.0, 5.0), 0.3) is None
    w.set_static_rect(5.0, 0.0, 5.25, 10.0, occupied=False)
    w.add_movable("box", 5.0, 5.0, (1.0, 1.0))
    pts = w.persistent_path((1.0, 5.0), (9.0, 5.0), 0.3)
    assert pts is not None and len(pts) > 2  # around the box
    assert len(w._fields) == 1


def test_least_recently_used_trees_are_dropped_first():
    grid = OccupancyGrid.from_array(np.zeros((10, 10), dtype=bool), 1.0)
    cache = NavFieldCache(grid, max_fields=2)
    cache.path((0.5, 0.5), (9.5, 9.5))
    cache.path((0.5, 0.5), (5.5, 5.5))
    cache.path((2.5, 0.5), (9.5, 9.5))  # touches the first goal again
    cache.path((0.5, 0.5), (1.5, 8.5))  # evicts (5, 5), not (9, 9)
    assert sorted(cache._fields) == sorted([9 * 10 + 9, 8 * 10 + 1])
