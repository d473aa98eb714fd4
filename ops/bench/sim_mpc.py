"""Benchmark of the simulator core: MPC step time (vectorised vs a naive Python-loop build),
cross-track error on the lab's longest route, and A* (own vs networkx) on the lab and a larger map.

Run: .venv/bin/python ops/bench/sim_mpc.py [--quick]   (prints one `name: value unit` line per figure)
Peers: the naive LTV-MPC (matrices rebuilt in Python loops each step, same OSQP);
the issue's measurements elsewhere: naive 242 us/step (142 us building), CasADi/IPOPT NMPC 1.57 ms.
"""

from __future__ import annotations

import itertools
import math
import sys
import time

import numpy as np
import osqp

from orchestrator.resources import data_path
from sim.gridmap import OccupancyGrid
from sim.mpc import LtvMpc, build_qp_loops, wrap_angle
from sim.navfield import NavFieldCache
from sim.pathplan import astar_grid, astar_networkx, grid_graph, plan_path
from sim.robot import NavState, Robot, RobotParams
from sim.world import World

LAB = {
    "dock": (0, 0),
    "warehouse_1": (8, 6),
    "warehouse_2": (8, -6),
    "workstation_1": (2, 8),
    "workstation_2": (4, 3),
    "workstation_3": (12, 2),
}


def line(name: str, value: float, unit: str) -> None:
    print(f"{name}: {value:.4g} {unit}")


def longest_route(grid: OccupancyGrid, params: RobotParams) -> tuple[str, str, float]:
    inflated = grid.inflated(params.radius + params.planning_margin)
    best = ("", "", 0.0)
    for a, b in itertools.combinations(sorted(LAB), 2):
        pts = plan_path(inflated, LAB[a], LAB[b])
        length = sum(math.dist(p, q) for p, q in zip(pts, pts[1:]))
        if length > best[2]:
            best = (a, b, length)
    return best


class RecordingMpc(LtvMpc):
    """LtvMpc that times each control() call and keeps its inputs for the naive replay."""

    def __init__(self, params) -> None:
        super().__init__(params)
        self.calls: list[tuple] = []
        self.step_times: list[float] = []
        self.osqp_times: list[float] = []
        self.cpu_times: list[float] = []

    def control(self, state, ref, u_prev):
        c0, t0 = time.thread_time(), time.perf_counter()
        res = super().control(state, ref, u_prev)
        self.step_times.append(time.perf_counter() - t0)
        self.cpu_times.append(time.thread_time() - c0)
        self.osqp_times.append(res.solve_time)
        self.calls.append((tuple(state), tuple(r.copy() for r in ref), tuple(u_prev)))
        return res


def drive_route(grid: OccupancyGrid, params: RobotParams, a: str, b: str):
    world = World(grid)
    start, goal = LAB[a], LAB[b]
    heading = math.atan2(goal[1] - start[1], goal[0] - start[0])
    robot = Robot("bench", params, (*start, heading), world)
    robot.start_navigation(goal, 0.0)
    robot._mpc = mpc = RecordingMpc(params.mpc(0.1))
    robot._mpc_dt = 0.1
    errors, now, walls = [], 0.0, []
    while robot.navigating and now < 300:
        t0 = time.perf_counter()
        robot.control_step(now, 0.1)
        walls.append(time.perf_counter() - t0)
        now += 0.1
        if robot._mode == "track":
            x, y, _ = robot.pose
            errors.append(robot.path.cross_track(x, y, robot.path.project(x, y, robot._index)))
    assert robot.status.state is NavState.ARRIVED, robot.status
    return mpc, np.asarray(errors), walls, now


def naive_replay(mpc: RecordingMpc):
    """The same QPs, rebuilt from scratch with Python loops and pushed into one OSQP with update()."""
    p = mpc.p
    N, dt = p.horizon, p.dt
    solver = None
    totals, builds, solves = [], [], []
    for state, ref, u_prev in mpc.calls:
        t0 = time.perf_counter()
        xr, yr, thr, vr, wr, cr, sr = ref
        e0 = [state[0] - xr[0], state[1] - yr[0], float(wrap_angle(state[2] - thr[0]))]
        residual = [
            (
                xr[k] + dt * vr[k] * cr[k] - xr[k + 1],
                yr[k] + dt * vr[k] * sr[k] - yr[k + 1],
                thr[k] + dt * wr[k] - thr[k + 1],
            )
            for k in range(N)
        ]
        P, q, A, lo, hi = build_qp_loops(p, e0, cr, sr, vr, wr, residual, u_prev)
        t1 = time.perf_counter()
        if solver is None:
            solver = osqp.OSQP()
            solver.setup(
                P,
                q,
                A,
                lo,
                hi,
                verbose=False,
                warm_starting=True,
                polishing=False,
                eps_abs=p.eps,
                eps_rel=p.eps,
                max_iter=p.max_iter,
                scaling=p.scaling,
                check_termination=p.check_termination,
                adaptive_rho_interval=25,
            )
        else:
            solver.update(Px=P.data, Ax=A.data, l=lo, u=hi)
        res = solver.solve(raise_error=False)
        t2 = time.perf_counter()
        totals.append(t2 - t0)
        builds.append(t1 - t0)
        solves.append(res.info.solve_time)
    return np.asarray(totals), np.asarray(builds), np.asarray(solves)


def warehouse_map(width: float = 40.0, height: float = 30.0, res: float = 0.05) -> OccupancyGrid:
    """Outer walls and rows of shelves with cross aisles: a larger map for the planner figures."""
    occ = np.zeros((round(height / res), round(width / res)), dtype=bool)
    occ[:4, :] = occ[-4:, :] = occ[:, :4] = occ[:, -4:] = True
    grid = OccupancyGrid.from_array(occ, res)
    for x in np.arange(4.0, width - 4.0, 3.0):
        for y0, y1 in ((3.0, 13.0), (17.0, 27.0)):
            grid = grid.with_rect(x, y0, x + 1.0, y1)
    return grid


def astar_figures(name: str, grid: OccupancyGrid, routes, radius: float) -> None:
    inflated = grid.inflated(radius)
    t0 = time.perf_counter()
    graph = grid_graph(inflated.blocked)
    line(f"astar_{name}_networkx_graph_build", (time.perf_counter() - t0) * 1e3, "ms")
    own, nx_ = [], []
    for a, b in routes:
        s, g = inflated.world_to_cell(*a), inflated.world_to_cell(*b)
        t0 = time.perf_counter()
        p1 = astar_grid(inflated.blocked, s, g)
        t1 = time.perf_counter()
        p2 = astar_networkx(graph, s, g)
        t2 = time.perf_counter()
        assert (p1 is None) == (p2 is None)
        own.append(t1 - t0)
        nx_.append(t2 - t1)
    line(f"astar_{name}_own_median", np.median(own) * 1e3, "ms")
    line(f"astar_{name}_own_max", np.max(own) * 1e3, "ms")
    line(f"astar_{name}_networkx_median", np.median(nx_) * 1e3, "ms")
    line(f"astar_{name}_networkx_max", np.max(nx_) * 1e3, "ms")
    for coarse in (0.05, 0.15):  # plan_path: fine A* only, and coarse-first (the default)
        times = []
        for a, b in routes:
            t0 = time.perf_counter()
            plan_path(inflated, a, b, coarse=coarse)
            times.append(time.perf_counter() - t0)
        line(f"plan_path_{name}_cells_{coarse}m_median", np.median(times) * 1e3, "ms")
        line(f"plan_path_{name}_cells_{coarse}m_max", np.max(times) * 1e3, "ms")
    # Cached Dijkstra trees (what robots use for the persistent world): first plan to a goal
    # pays for the tree, later plans to it from anywhere only walk it and string-pull.
    cache = NavFieldCache(inflated)
    first, later = [], []
    for a, b in routes + [(b, a) for a, b in routes] + routes:
        before = len(cache._fields)
        t0 = time.perf_counter()
        cache.path(a, b)
        (first if len(cache._fields) > before else later).append(time.perf_counter() - t0)
    line(f"navfield_{name}_first_plan_to_a_goal_median", np.median(first) * 1e3, "ms")
    line(f"navfield_{name}_cached_plan_median", np.median(later) * 1e3, "ms")


def main() -> None:
    quick = "--quick" in sys.argv  # three lab routes, no warehouse map
    params = RobotParams()
    lab = OccupancyGrid.load(data_path("domains", "lab", "map.yaml"))
    a, b, length = longest_route(lab, params)
    print(f"# longest lab route: {a} -> {b}, {length:.2f} m (planned polyline)")
    mpc, errors, _, sim_time = drive_route(lab, params, a, b)
    line("mpc_cross_track_rms_longest_route", float(np.sqrt(np.mean(errors**2))) * 100, "cm")
    line("mpc_cross_track_max_longest_route", float(np.abs(errors).max()) * 100, "cm")
    line("robot_longest_route_sim_time", sim_time, "s")
    # Step times over every lab route (about 2,000 steps) so the p99 is more than two samples.
    steps, cpu, osqp_times, calls, robot_steps = [], [], [], [], []
    for a, b in list(itertools.combinations(sorted(LAB), 2))[: 3 if quick else None]:
        m, _, step_wall, _ = drive_route(lab, params, a, b)
        steps += m.step_times
        cpu += m.cpu_times
        osqp_times += m.osqp_times
        calls += m.calls
        robot_steps += step_wall
    mpc.calls = calls
    t = np.asarray(steps) * 1e6
    o = np.asarray(osqp_times) * 1e6
    c = np.asarray(cpu) * 1e6
    print(f"# {len(t)} MPC steps over 15 lab routes; wall p99 includes preemption on a shared machine")
    line("mpc_step_median", np.median(t), "us")
    line("mpc_step_p99", np.percentile(t, 99), "us")
    line("mpc_step_cpu_median", np.median(c), "us")
    line("mpc_step_cpu_p99", np.percentile(c, 99), "us")
    line("mpc_osqp_solve_median", np.median(o), "us")
    line("mpc_osqp_solve_p99", np.percentile(o, 99), "us")
    nt, nb, ns = naive_replay(mpc)
    line("mpc_naive_loops_step_median", np.median(nt) * 1e6, "us")
    line("mpc_naive_loops_step_p99", np.percentile(nt, 99) * 1e6, "us")
    line("mpc_naive_loops_build_median", np.median(nb) * 1e6, "us")
    line("mpc_naive_loops_osqp_solve_median", np.median(ns) * 1e6, "us")
    line("mpc_speedup_vs_naive_loops", np.median(nt) * 1e6 / np.median(t), "x")
    r = np.asarray(robot_steps) * 1e6
    line("robot_control_step_median", np.median(r), "us")
    line("robot_control_step_mean_incl_planning", np.mean(r), "us")

    routes = list(itertools.combinations([LAB[k] for k in sorted(LAB)], 2))
    astar_figures("lab", lab, routes, params.radius + params.planning_margin)
    if quick:
        return
    big = warehouse_map()
    rng = np.random.default_rng(0)
    free = big.inflated(0.4)
    pts = []
    while len(pts) < 20:
        x, y = rng.uniform(1, 39), rng.uniform(1, 29)
        if free.is_free(x, y):
            pts.append((x, y))
    astar_figures("warehouse40x30", big, list(zip(pts[0::2], pts[1::2])), 0.4)


if __name__ == "__main__":
    main()
