"""Where a standing robot steps to so that a robot it blocks can pass: a spot off the other's route.

A robot that waits for nothing in particular (no running action: a mission waiting for
help, between missions, planning) and stands in the way of a robot that has made no
progress for a while moves aside, as a fleet's "responsive wait" does, instead of holding
the lane until someone comes. `aside_spot` is the geometry: the nearest cell it can reach
over free cells, within a reach, that keeps a clearance from every point of the other's
route. All of it is integer cell arithmetic, so the choice is the same on every CPU.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from sim.gridmap import OccupancyGrid

_EIGHT = np.ones((3, 3), dtype=bool)


def aside_spot(
    grid: OccupancyGrid,
    start: tuple[float, float],
    route: np.ndarray,
    clearance: float,
    reach: float,
) -> tuple[float, float] | None:
    """The centre of the nearest free cell reachable from `start` within `reach` metres whose
    distance to every point of `route` (an (n, 2) array of x, y, densely sampled) is at least
    `clearance`, or None. `grid` is already inflated by the stepping robot's size."""
    res = grid.resolution
    rows, cols = grid.shape
    r0, c0 = grid.world_to_cell(*start)
    if not grid.in_bounds(r0, c0):
        return None
    span = math.ceil(reach / res)
    lo_r, hi_r = max(0, r0 - span), min(rows, r0 + span + 1)
    lo_c, hi_c = max(0, c0 - span), min(cols, c0 + span + 1)
    free = ~grid.blocked[lo_r:hi_r, lo_c:hi_c]
    sr, sc = r0 - lo_r, c0 - lo_c
    if not free[sr, sc]:
        return None
    labels, _ = ndimage.label(free, structure=_EIGHT)
    reachable = labels == labels[sr, sc]
    rr, cc = np.nonzero(reachable)  # row-major: the tie-break below is by cell index
    dr, dc = rr - sr, cc - sc
    d_start = dr * dr + dc * dc
    near = d_start <= span * span
    rr, cc, d_start = rr[near], cc[near], d_start[near]
    keep = math.ceil(clearance / res)
    # The route's cells in the window grown by `keep` on every side (cells beyond it are too far to matter);
    # each window cell's nearest route cell by the exact Euclidean transform, its squared distance in integers.
    h, w = hi_r - lo_r + 2 * keep, hi_c - lo_c + 2 * keep
    route_cells = np.array([grid.world_to_cell(float(x), float(y)) for x, y in route], dtype=np.int64).reshape(-1, 2)
    route_r, route_c = route_cells[:, 0] - lo_r + keep, route_cells[:, 1] - lo_c + keep
    inside = (route_r >= 0) & (route_r < h) & (route_c >= 0) & (route_c < w)
    if inside.any():
        on_route = np.zeros((h, w), dtype=bool)
        on_route[route_r[inside], route_c[inside]] = True
        nearest = ndimage.distance_transform_edt(~on_route, return_distances=False, return_indices=True)
        gr, gc = rr + keep, cc + keep
        across_r, across_c = nearest[0][gr, gc] - gr, nearest[1][gr, gc] - gc
        ok = across_r * across_r + across_c * across_c >= keep * keep
        rr, cc, d_start = rr[ok], cc[ok], d_start[ok]
    if not len(rr):
        return None
    best = int(np.argmin(d_start))
    return grid.cell_to_world(int(rr[best]) + lo_r, int(cc[best]) + lo_c)


__all__ = ["aside_spot"]
