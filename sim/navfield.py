"""Cached shortest-path trees to goals: one scipy Dijkstra per (grid, goal), reused for any start.

Robots drive between a few named locations on a grid that rarely changes, so a
tree rooted at each goal answers every later plan to it by walking predecessors.
Same graph as `astar_grid` (8-connected, no corner cutting), so same path costs.
Not aware of people or robots: the caller checks the path against them.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

from sim.gridmap import OccupancyGrid
from sim.pathplan import finish_path, snap_to_free


def grid_csgraph(blocked: np.ndarray) -> sp.csr_matrix:
    """The free cells' 8-connected graph as a sparse matrix over flat cell indices."""
    h, w = blocked.shape
    free = ~blocked
    idx = np.arange(h * w).reshape(h, w)
    rows, cols, weights = [], [], []
    for dr, dc, cost in ((0, 1, 1.0), (1, 0, 1.0), (1, 1, math.sqrt(2.0)), (1, -1, math.sqrt(2.0))):
        r0, r1 = slice(0, h - dr), slice(dr, h)
        c0 = slice(max(0, -dc), w - max(0, dc))
        c1 = slice(max(0, dc), w + min(0, dc))
        ok = free[r0, c0] & free[r1, c1]
        if dr and dc:
            ok &= free[r0, c1] & free[r1, c0]
        rows.append(idx[r0, c0][ok])
        cols.append(idx[r1, c1][ok])
        weights.append(np.full(int(ok.sum()), cost))
    n = h * w
    return sp.csr_matrix((np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))


class NavFieldCache:
    """Predecessor trees per goal cell on one fixed grid; beyond `max_fields` the least
    recently used tree is dropped."""

    def __init__(self, grid: OccupancyGrid, max_fields: int = 64) -> None:
        self.grid = grid
        self.max_fields = max_fields
        self._graph: sp.csr_matrix | None = None
        self._fields: dict[int, np.ndarray] = {}

    def _tree(self, goal: int) -> np.ndarray:
        tree = self._fields.pop(goal, None)  # re-inserted below: least recently used goes first
        if tree is None:
            if self._graph is None:
                self._graph = grid_csgraph(self.grid.blocked)
            _, tree = dijkstra(self._graph, directed=False, indices=goal, return_predecessors=True)
            if len(self._fields) >= self.max_fields:
                del self._fields[next(iter(self._fields))]
        self._fields[goal] = tree
        return tree

    def path(
        self, start: tuple[float, float], goal: tuple[float, float], snap: float = 0.3
    ) -> list[tuple[float, float]] | None:
        """Like `plan_path` on this grid (snapping, string pulling), or None if unreachable."""
        grid = self.grid
        s = snap_to_free(grid, *start, snap)
        g = snap_to_free(grid, *goal, snap)
        if s is None or g is None:
            return None
        w = grid.shape[1]
        gi, n = g[0] * w + g[1], s[0] * w + s[1]
        tree = self._tree(gi)
        cells = [n]
        while n != gi:
            n = int(tree[n])
            if n < 0:
                return None
            cells.append(n)
        points = [grid.cell_to_world(*divmod(c, w)) for c in cells]
        return finish_path(grid, start, goal, points)
