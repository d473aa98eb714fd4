"""Global planning: A* shortest paths around walls, no path -> None, networkx agrees, string pulling."""

import math

import numpy as np

from sim.gridmap import OccupancyGrid
from sim.pathplan import astar_grid, astar_networkx, coarsen, grid_graph, line_of_sight, plan_path


def cost(cells):
    return sum(math.dist(a, b) for a, b in zip(cells, cells[1:]))


def room_with_wall():
    """10 x 10 cells, a wall in column 5 from row 0 to row 7: the way round is over the top."""
    occ = np.zeros((10, 10), dtype=bool)
    occ[0:8, 5] = True
    return occ


def test_astar_finds_the_shortest_path_around_a_wall():
    occ = room_with_wall()
    cells = astar_grid(occ, (0, 0), (0, 9))
    assert cells[0] == (0, 0) and cells[-1] == (0, 9)
    assert all(not occ[c] for c in cells)
    # up 8 rows to clear the wall (row 8), across, and down: 4 straight + 2*7 diagonal... exact optimum:
    # Optimum over the wall top (row 8, passing cells (8,4)..(8,6) without cutting the corner):
    # (0,0)->(8,4) octile 4*sqrt2+4, then 2 across, then (8,6)->(0,9) octile 3*sqrt2+5.
    assert math.isclose(cost(cells), 11 + 7 * math.sqrt(2))
    assert math.isclose(cost(cells), cost(astar_networkx(grid_graph(occ), (0, 0), (0, 9))))
    for a, b in zip(cells, cells[1:]):
        assert max(abs(a[0] - b[0]), abs(a[1] - b[1])) == 1


def test_astar_does_not_cut_blocked_corners():
    occ = np.zeros((3, 3), dtype=bool)
    occ[0, 1] = occ[1, 0] = True
    assert astar_grid(occ, (0, 0), (1, 1)) is None


def test_no_path_gives_none():
    occ = np.zeros((10, 10), dtype=bool)
    occ[:, 5] = True
    assert astar_grid(occ, (0, 0), (0, 9)) is None
    assert astar_networkx(grid_graph(occ), (0, 0), (0, 9)) is None
    assert astar_grid(occ, (0, 0), (0, 5)) is None  # goal inside the wall
    assert astar_grid(occ, (0, 0), (20, 20)) is None  # goal outside the grid


def test_own_astar_and_networkx_agree_on_cost_in_random_mazes():
    rng = np.random.default_rng(5)
    for _ in range(5):
        occ = rng.random((30, 40)) < 0.25
        occ[0, 0] = occ[29, 39] = False
        a = astar_grid(occ, (0, 0), (29, 39))
        b = astar_networkx(grid_graph(occ), (0, 0), (29, 39))
        assert (a is None) == (b is None)
        if a is not None:
            assert math.isclose(cost(a), cost(b), rel_tol=1e-12)


def test_plan_path_returns_a_short_free_polyline_in_world_coordinates():
    occ = np.zeros((100, 100), dtype=bool)
    occ[0:80, 50:52] = True
    grid = OccupancyGrid.from_array(occ, 0.1, (-5.0, -5.0)).inflated(0.3)
    pts = plan_path(grid, (-3.0, -4.0), (3.0, -4.0))
    assert pts[0] == (-3.0, -4.0) and pts[-1] == (3.0, -4.0)
    assert len(pts) <= 6  # string pulling leaves few corners
    for a, b in zip(pts, pts[1:]):
        assert line_of_sight(grid, a, b)
    length = sum(math.dist(a, b) for a, b in zip(pts, pts[1:]))
    # The taut path over the inflated wall top (x -0.3..0.5 at y 3.3) is 16.3 m long.
    taut = math.hypot(2.7, 7.3) + 0.8 + math.hypot(2.5, 7.3)
    assert taut - 0.1 < length < taut * 1.03


def test_plan_path_snaps_a_start_inside_the_inflated_band():
    occ = np.zeros((40, 40), dtype=bool)
    occ[:, 0:2] = True
    grid = OccupancyGrid.from_array(occ, 0.1).inflated(0.3)
    assert not grid.is_free(0.45, 2.0)
    pts = plan_path(grid, (0.45, 2.0), (3.0, 2.0))
    assert pts is not None and pts[0] == (0.45, 2.0) and grid.is_free(*pts[1])
    assert plan_path(grid, (0.45, 2.0), (3.0, 2.0), snap=0.01) is None


def test_coarse_first_planning_falls_back_to_the_fine_grid_for_narrow_gaps():
    # A wall across the room with a gap of 3 fine cells (0.15 m) the coarse 4-cell blocks cannot see.
    occ = np.zeros((80, 80), dtype=bool)
    occ[40:42, :] = True
    occ[40:42, 37:40] = False
    grid = OccupancyGrid.from_array(occ, 0.05)
    assert coarsen(grid.blocked, 4)[10].all()  # closed when coarse
    pts = plan_path(grid, (1.0, 0.5), (1.0, 3.5), coarse=0.2)
    assert pts is not None
    assert any(abs(x - 1.9) < 0.1 for x, _ in pts)  # through the gap
    for a, b in zip(pts, pts[1:]):
        assert line_of_sight(grid, a, b)


def test_coarse_and_fine_planning_give_nearly_the_same_length():
    occ = np.zeros((200, 200), dtype=bool)
    for c in range(20, 180, 40):
        occ[20:170, c : c + 10] = True
    grid = OccupancyGrid.from_array(occ, 0.05).inflated(0.3)
    fine = plan_path(grid, (0.5, 9.5), (9.5, 0.5), coarse=0.05)
    rough = plan_path(grid, (0.5, 9.5), (9.5, 0.5), coarse=0.2)
    length = lambda p: sum(math.dist(a, b) for a, b in zip(p, p[1:]))  # noqa: E731
    assert length(fine) <= length(rough) < 1.03 * length(fine)
