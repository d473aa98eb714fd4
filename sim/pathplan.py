"""Global path planning: 8-connected A* on an (inflated) occupancy grid, then string pulling.

`plan_path` is what robots call: snap start/goal onto free cells, A*, shortcut
to a polyline of world waypoints. `astar_grid` is an own A* over flat indices
(chosen over networkx after measuring, see ops/bench/sim_mpc.py);
`astar_networkx` is kept as the measured alternative. Smoothing is refpath's job.
"""

from __future__ import annotations

import heapq
import math

import numpy as np

from orchestrator import fmath
from sim.gridmap import OccupancyGrid

_SQRT2 = math.sqrt(2.0)


def astar_grid(blocked: np.ndarray, start: tuple[int, int], goal: tuple[int, int]) -> list[tuple[int, int]] | None:
    """Shortest 8-connected cell path from start to goal (row, col), or None.

    Diagonal moves may not cut a blocked corner. Ties break on (f, h, cell
    index), so the result is deterministic.
    """
    h, w = blocked.shape
    if not (0 <= start[0] < h and 0 <= start[1] < w and 0 <= goal[0] < h and 0 <= goal[1] < w):
        return None
    if blocked[start] or blocked[goal]:
        return None
    # A one-cell blocked border removes every bounds check from the inner loop.
    W = w + 2
    free = (~np.pad(blocked, 1, constant_values=True)).ravel().tolist()
    s = (start[0] + 1) * W + start[1] + 1
    g = (goal[0] + 1) * W + goal[1] + 1
    gr, gc = divmod(g, W)
    straight = (1, -1, W, -W)
    diagonal = ((W + 1, 1, W), (W - 1, -1, W), (-W + 1, 1, -W), (-W - 1, -1, -W))
    inf = math.inf
    dist = [inf] * len(free)
    parent = [-1] * len(free)
    done = bytearray(len(free))
    dist[s] = 0.0
    k = _SQRT2 - 2.0
    r0, c0 = divmod(s, W)
    dr, dc = abs(r0 - gr), abs(c0 - gc)
    h0 = dr + dc + k * (dr if dr < dc else dc)
    heap = [(h0, h0, s)]
    push, pop = heapq.heappush, heapq.heappop
    moves = [(d, 1.0, 0, 0) for d in straight] + [(d, _SQRT2, a, b) for d, a, b in diagonal]
    while heap:
        _, _, n = pop(heap)
        if n == g:
            break
        if done[n]:
            continue
        done[n] = 1
        gn = dist[n]
        for d, step, a, b in moves:
            m = n + d
            if not free[m] or done[m] or (a and not (free[n + a] and free[n + b])):
                continue
            nd = gn + step
            if nd < dist[m]:
                dist[m] = nd
                parent[m] = n
                # octile distance to the goal, inlined: this loop is the planner's hot path
                rm, cm = divmod(m, W)
                dr = rm - gr if rm > gr else gr - rm
                dc = cm - gc if cm > gc else gc - cm
                hm = dr + dc + k * (dr if dr < dc else dc)
                push(heap, (nd + hm, hm, m))
    else:
        return None
    cells = []
    n = g
    while n != -1:
        r, c = divmod(n, W)
        cells.append((r - 1, c - 1))
        n = parent[n]
    cells.reverse()
    return cells


def grid_graph(blocked: np.ndarray):  # -> networkx.Graph
    """The 8-connected graph of free cells, as astar_grid sees it (for the networkx variant)."""
    import networkx as nx

    graph = nx.Graph()
    h, w = blocked.shape
    free = ~blocked
    rows, cols = np.nonzero(free)
    graph.add_nodes_from(zip(rows.tolist(), cols.tolist(), strict=True))
    for dr, dc, cost in ((0, 1, 1.0), (1, 0, 1.0), (1, 1, _SQRT2), (1, -1, _SQRT2)):
        r2, c2 = rows + dr, cols + dc
        inside = (r2 < h) & (c2 >= 0) & (c2 < w)
        r1, c1, r2, c2 = rows[inside], cols[inside], r2[inside], c2[inside]
        ok = free[r2, c2]
        if dr and dc:
            ok &= free[r1, c2] & free[r2, c1]
        graph.add_edges_from(
            ((a, b), (c, d), {"weight": cost})
            for a, b, c, d in zip(r1[ok].tolist(), c1[ok].tolist(), r2[ok].tolist(), c2[ok].tolist(), strict=True)
        )
    return graph


def astar_networkx(graph, start: tuple[int, int], goal: tuple[int, int]) -> list[tuple[int, int]] | None:
    """networkx.astar_path on `grid_graph(...)` with the octile heuristic, or None."""
    import networkx as nx

    def octile(a: tuple[int, int], b: tuple[int, int]) -> float:
        dr, dc = abs(a[0] - b[0]), abs(a[1] - b[1])
        return dr + dc + (_SQRT2 - 2.0) * min(dr, dc)

    if start not in graph or goal not in graph:
        return None
    try:
        return nx.astar_path(graph, start, goal, heuristic=octile, weight="weight")
    except nx.NetworkXNoPath:
        return None


def snap_to_free(grid: OccupancyGrid, x: float, y: float, max_dist: float) -> tuple[int, int] | None:
    """The free cell nearest to (x, y) within max_dist metres (the point's own cell if free)."""
    r, c = grid.world_to_cell(x, y)
    if grid.in_bounds(r, c) and not grid.blocked[r, c]:
        return r, c
    k = max(1, math.ceil(max_dist / grid.resolution))
    h, w = grid.shape
    r0, r1, c0, c1 = max(0, r - k), min(h, r + k + 1), max(0, c - k), min(w, c + k + 1)
    if r0 >= r1 or c0 >= c1:
        return None
    rr, cc = np.nonzero(~grid.blocked[r0:r1, c0:c1])
    if rr.size == 0:
        return None
    rr, cc = rr + r0, cc + c0
    dr, dc = rr - r, cc - c
    d2 = dr * dr + dc * dc  # integers: exact
    i = int(np.argmin(d2))  # argmin returns the first minimum: deterministic
    reach = int(d2[i]) * grid.resolution * grid.resolution
    if reach > max_dist * max_dist:
        return None
    return int(rr[i]), int(cc[i])


def line_of_sight(grid: OccupancyGrid, a: tuple[float, float], b: tuple[float, float]) -> bool:
    """True if the straight segment a-b stays in free cells (sampled at a quarter cell)."""
    length = fmath.hypot(b[0] - a[0], b[1] - a[1])
    n = max(2, math.ceil(length / (0.25 * grid.resolution)) + 1)
    t = np.linspace(0.0, 1.0, n)
    return bool(grid.free_mask(a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])).all())


def shortcut(grid: OccupancyGrid, points: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """String pulling: from each kept waypoint jump to a far one it can see.

    The jump is found by galloping (double the stride while visible, halve it
    when not), so a path of n cells costs O(log n) visibility checks per kept
    waypoint; every kept segment is checked, so the result is always free.
    """
    n = len(points)
    if n <= 2:
        return list(points)
    out = [points[0]]
    anchor = 0
    while anchor < n - 1:
        best, stride = anchor + 1, 1  # the next cell is adjacent: always visible
        while best < n - 1:
            probe = min(n - 1, best + stride)
            if line_of_sight(grid, points[anchor], points[probe]):
                best = probe
                stride *= 2
            elif stride == 1:
                break
            else:
                stride //= 2
        out.append(points[best])
        anchor = best
    return out


def coarsen(blocked: np.ndarray, factor: int) -> np.ndarray:
    """Blocks of factor x factor cells, blocked if any cell in them is (outside counts as blocked)."""
    h, w = blocked.shape
    H, W = -(-h // factor), -(-w // factor)
    padded = np.ones((H * factor, W * factor), dtype=bool)
    padded[:h, :w] = blocked
    return padded.reshape(H, factor, W, factor).any(axis=(1, 3))


def _coarse_cells(grid: OccupancyGrid, s: tuple[int, int], g: tuple[int, int], factor: int):
    """A* on the coarsened grid, as world points of coarse cell centres; None if it cannot say."""
    coarse = coarsen(grid.blocked, factor)
    cs, cg = (s[0] // factor, s[1] // factor), (g[0] // factor, g[1] // factor)
    if coarse[cs] or coarse[cg]:
        return None
    cells = astar_grid(coarse, cs, cg)
    if cells is None:
        return None
    res, (ox, oy) = grid.resolution * factor, grid.origin
    return [(ox + (c + 0.5) * res, oy + (r + 0.5) * res) for r, c in cells]


def plan_path(
    grid: OccupancyGrid,
    start: tuple[float, float],
    goal: tuple[float, float],
    snap: float = 0.3,
    coarse: float = 0.15,
) -> list[tuple[float, float]] | None:
    """A polyline of world waypoints from start to goal on `grid` (already inflated), or None.

    Start and goal are snapped onto the nearest free cell within `snap` metres
    (a robot stopped close to an obstacle sits in the inflated band). A* runs
    first on cells of about `coarse` metres (conservative: a coarse cell is
    blocked if any fine cell is); only if that finds nothing does the fine grid
    decide, so a "no path" answer is always the fine grid's.
    """
    s = snap_to_free(grid, *start, snap)
    g = snap_to_free(grid, *goal, snap)
    if s is None or g is None:
        return None
    factor = max(1, round(coarse / grid.resolution))
    points = _coarse_cells(grid, s, g, factor) if factor > 1 else None
    if points is not None:
        points = [grid.cell_to_world(*s)] + points[1:-1] + [grid.cell_to_world(*g)]
    else:
        cells = astar_grid(grid.blocked, s, g)
        if cells is None:
            return None
        # String pulling over every cell (not only turns) gets close to the taut path.
        points = [grid.cell_to_world(r, c) for r, c in cells]
    return finish_path(grid, start, goal, points)


def finish_path(
    grid: OccupancyGrid, start: tuple[float, float], goal: tuple[float, float], points: list[tuple[float, float]]
) -> list[tuple[float, float]]:
    """Put the exact start/goal on a cell path's ends (where free) and string-pull it."""
    points[0] = start if grid.is_free(*start) else points[0]
    points[-1] = goal if grid.is_free(*goal) else points[-1]
    pts = shortcut(grid, points)
    if not grid.is_free(*start) and fmath.dist(start, pts[0]) > 1e-9:
        pts.insert(0, start)
    if len(pts) == 1:
        pts.append(pts[0])
    return pts
