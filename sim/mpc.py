"""Linear time-varying MPC for a unicycle tracking a reference, solved as a sparse QP with OSQP.

The QP (error states e_0..e_N, input deviations du_0..du_{N-1} from the
reference inputs) is built once; each step only overwrites the numbers of the
linearised dynamics and the bounds with vectorised numpy and calls
`OSQP.update(Ax=, l=, u=)`, keeping the sparsity pattern and the warm start.
It does not plan, smooth or check obstacles: it tracks what it is given. The
reference brings cos and sin of its headings (`sim.refpath.RefPath.window`), so a
step does only IEEE-exact arithmetic besides OSQP's own (portable: sqrt and fmod are
its only libm calls, and no CPU dispatch). `warm_state()` / `LtvMpc.restored` carry the
solver's adaptive rho and warm start over to a fresh solver, so a restored controller
continues bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import osqp
import scipy.sparse as sp

from orchestrator import fmath
from sim.statecodec import Reader, SnapshotError, floats_b64

_OK = (osqp.SolverStatus.OSQP_SOLVED, osqp.SolverStatus.OSQP_SOLVED_INACCURATE)  # needs osqp >= 1.0


@dataclass(frozen=True, slots=True)
class MpcParams:
    """Horizon, weights and limits. Rates are per second (a_max m/s^2, alpha_max rad/s^2)."""

    horizon: int = 20
    dt: float = 0.1
    q_xy: float = 40.0
    q_theta: float = 4.0
    q_terminal: float = 4.0  # multiplies Q on the last error state
    r_v: float = 0.5
    r_w: float = 0.2
    r_rate: float = 1.0  # weight of (du_k - du_{k-1})^2
    v_min: float = 0.0
    v_max: float = 1.0
    w_max: float = 1.5
    a_max: float = 0.8
    alpha_max: float = 3.0
    eps: float = 1e-3
    max_iter: int = 200
    check_termination: int = 5
    scaling: int = 0  # rescaling on every matrix update costs more than it saves here
    rho: float = 0.1

    def __post_init__(self) -> None:
        if not (isinstance(self.horizon, int) and self.horizon >= 1):
            raise ValueError(f"MpcParams.horizon must be an integer >= 1, got {self.horizon!r}")
        for name in ("dt", "w_max", "a_max", "alpha_max", "eps"):
            if not getattr(self, name) > 0:
                raise ValueError(f"MpcParams.{name} must be positive, got {getattr(self, name)!r}")
        if not self.v_min < self.v_max:
            raise ValueError(f"MpcParams: need v_min < v_max, got {self.v_min} and {self.v_max}")


@dataclass(slots=True)
class MpcResult:
    """The first input to apply, whether OSQP solved the QP, and its own timing/iterations."""

    v: float
    w: float
    ok: bool
    iterations: int
    solve_time: float


def wrap_angle(a):
    """Angle(s) wrapped to [-pi, pi) (exact: a float remainder)."""
    return (a + fmath.PI) % fmath.TAU - fmath.PI


class LtvMpc:
    """One robot's MPC; keep one instance per robot so warm starts carry over."""

    def __init__(self, params: MpcParams = MpcParams(), fast: bool = True) -> None:
        self.p = p = params
        N, dt = p.horizon, p.dt
        self.nx, self.nu = 3 * (N + 1), 2 * N
        n = self.nx + self.nu
        eu = self.nx  # first du column

        # P (upper triangle): error weights, input weights, and the du-difference penalty.
        qdiag = np.zeros(self.nx)
        qdiag[3:] = np.tile([p.q_xy, p.q_xy, p.q_theta], N)
        qdiag[-3:] *= p.q_terminal
        rdiag = np.tile([p.r_v, p.r_w], N) + 2.0 * p.r_rate
        rdiag[-2:] -= p.r_rate  # the last du has one difference term, not two
        rows = list(range(n))
        cols = list(range(n))
        vals = list(qdiag) + list(rdiag)
        for k in range(1, N):
            for j in range(2):
                rows.append(eu + 2 * (k - 1) + j)
                cols.append(eu + 2 * k + j)
                vals.append(-p.r_rate)
        P = sp.csc_matrix((vals, (rows, cols)), shape=(n, n))

        # A: rows [e0 = e_init | dynamics | input bounds | rate bounds]; the slot of each
        # time-varying entry is remembered so updates touch only the data vector.
        r, c, v = [], [], []
        slots = {"a02": [], "a12": [], "b00": [], "b10": []}

        def add(row: int, col: int, val: float, slot: str | None = None) -> None:
            if slot is not None:
                slots[slot].append(len(v))
            r.append(row)
            c.append(col)
            v.append(val)

        for i in range(3):
            add(i, i, 1.0)
        for k in range(N):
            row = 3 + 3 * k
            for i in range(3):
                add(row + i, 3 * k + i, 1.0)
                add(row + i, 3 * (k + 1) + i, -1.0)
            add(row, 3 * k + 2, 0.0, "a02")
            add(row + 1, 3 * k + 2, 0.0, "a12")
            add(row, eu + 2 * k, 0.0, "b00")
            add(row + 1, eu + 2 * k, 0.0, "b10")
            add(row + 2, eu + 2 * k + 1, dt)
        r_in = 3 + 3 * N
        r_rate = r_in + 2 * N
        for k in range(N):
            for j in range(2):
                add(r_in + 2 * k + j, eu + 2 * k + j, 1.0)
                add(r_rate + 2 * k + j, eu + 2 * k + j, 1.0)
                if k:
                    add(r_rate + 2 * k + j, eu + 2 * (k - 1) + j, -1.0)
        m = r_rate + 2 * N
        nnz = len(v)
        # Build the CSC once with slot ids as data to learn where each COO entry lands.
        ids = sp.csc_matrix((np.arange(1, nnz + 1, dtype=float), (r, c)), shape=(m, n))
        ids.sort_indices()
        order = ids.data.astype(np.intp) - 1  # CSC position -> COO entry
        where = np.empty(nnz, dtype=np.intp)
        where[order] = np.arange(nnz)  # COO entry -> CSC position
        self._pos = {k: where[np.asarray(s, dtype=np.intp)] for k, s in slots.items()}
        self._Ax = np.asarray(v, dtype=float)[order]
        A = sp.csc_matrix((self._Ax.copy(), ids.indices, ids.indptr), shape=(m, n))

        self._l = np.zeros(m)
        self._u = np.zeros(m)
        self._r_dyn = slice(3, 3 + 3 * N)
        self._r_in = slice(r_in, r_rate)
        self._r_rate = slice(r_rate, m)
        self._du0 = slice(eu, eu + 2)
        self._lim_lo = np.tile([p.v_min, -p.w_max], N)
        self._lim_hi = np.tile([p.v_max, p.w_max], N)
        self._rate = np.tile([p.a_max * dt, p.alpha_max * dt], N)
        self.solver = osqp.OSQP()
        self.solver.setup(
            P,
            np.zeros(n),
            A,
            self._l,
            self._u,
            verbose=False,
            warm_starting=True,
            polishing=False,
            eps_abs=p.eps,
            eps_rel=p.eps,
            max_iter=p.max_iter,
            rho=p.rho,
            check_termination=p.check_termination,
            scaling=p.scaling,
            adaptive_rho=True,
            adaptive_rho_interval=25,  # a fixed interval: no timing-based rho
        )
        self.m, self.n = m, n
        self._xs, self._ys = np.zeros(n), np.zeros(m)
        self._shift_x, self._shift_y = self._shift_maps()
        self._pending_warm = False
        # Enough to rebuild OSQP's iterates on a fresh solver (warm_state): rho after the last
        # solve; and since the last solve that succeeded, the rho and warm start the first
        # failed one began from and the update() arguments of every failed one.
        self._rho = float(p.rho)
        self._warmed = False  # the last update() applied the shifted warm start
        self._update_args: tuple[np.ndarray, ...] = ()
        self._failed: list[tuple[np.ndarray, ...]] = []
        self._failed_from: tuple[float, bool] = (self._rho, False)
        # The wrapper's update()/solve() cost about a third of a step (clipping, a results
        # namespace per call); with fast=True we call its compiled solver object directly,
        # when it has the methods the wrapper itself calls. Same solver, same numbers.
        ext = getattr(self.solver, "_solver", None)
        needed = ("update_data_vec", "update_data_mat", "warm_start", "solve", "solution", "info")
        self._ext = ext if fast and all(hasattr(ext, a) for a in needed) else None

    def update(self, e0, c, s, v_ref, w_ref, residual, u_prev) -> None:
        """Write this step's numbers into the QP (all arrays; no Python loops).

        e0: (3,) state error at k=0; c, s, v_ref, w_ref: (N,) cos and sin of the reference
        heading, and the reference inputs, along the horizon; residual: (N, 3)
        f(xr_k, ur_k) - xr_{k+1}; u_prev: (2,) last applied input.
        """
        self._update_args = (e0, c, s, v_ref, w_ref, residual, u_prev)
        dt = self.p.dt
        Ax = self._Ax
        Ax[self._pos["a02"]] = -dt * v_ref * s
        Ax[self._pos["a12"]] = dt * v_ref * c
        Ax[self._pos["b00"]] = dt * c
        Ax[self._pos["b10"]] = dt * s
        l, u = self._l, self._u
        l[:3] = u[:3] = e0
        l[self._r_dyn] = u[self._r_dyn] = -residual.ravel()
        ur = np.empty(2 * len(v_ref))
        ur[0::2], ur[1::2] = v_ref, w_ref
        l[self._r_in] = self._lim_lo - ur
        u[self._r_in] = self._lim_hi - ur
        dur = np.empty_like(ur)
        dur[:2] = ur[:2] - np.minimum(np.maximum(u_prev, self._lim_lo[:2]), self._lim_hi[:2])
        dur[2:] = ur[2:] - ur[:-2]
        l[self._r_rate] = -self._rate - dur
        u[self._r_rate] = self._rate - dur
        ext = self._ext
        if ext is not None:
            ext.update_data_vec(q=None, l=l, u=u)
            ext.update_data_mat(P_x=None, P_i=None, A_x=Ax, A_i=None)
        else:
            self.solver.update(Ax=Ax, l=l, u=u)
        self._warmed = self._pending_warm
        if self._pending_warm:
            (ext or self.solver).warm_start(self._xs, self._ys)
            self._pending_warm = False

    def solve(self, v_ref0: float, w_ref0: float) -> MpcResult:
        """Solve the updated QP; the input is reference plus the first deviation."""
        ext = self._ext
        rho_before = self._rho
        if ext is not None:
            ext.solve()
            info, x, y = ext.info, ext.solution.x, ext.solution.y
        else:
            res = self.solver.solve(raise_error=False)
            info, x, y = res.info, res.x, res.y
        if info.rho_updates:  # counted per solve (every update resets OSQP's info)
            self._rho = float(self.solver._solver.get_settings().rho)
        ok = info.status_val in _OK
        if ok:
            self._failed = []
            self._warm_shifted(x, y)
            du = x[self._du0]
            v, w = v_ref0 + float(du[0]), w_ref0 + float(du[1])
        else:
            # OSQP goes on from this solve's own iterates, which it does not expose: keep
            # what re-makes them (warm_state replays the failed solves on a fresh solver).
            if not self._failed:
                self._failed_from = (rho_before, self._warmed)
            self._failed.append(self._update_args)
            v, w = v_ref0, w_ref0
        return MpcResult(v, w, ok, int(info.iter), float(info.solve_time))

    def _shift_maps(self) -> tuple[np.ndarray, np.ndarray]:
        """Index maps that shift a solution by one stage (the last stage repeated), primal and dual."""
        nx = self.nx
        ix = np.arange(self.n)
        sx = ix.copy()
        sx[: nx - 3] = ix[3:nx]
        sx[nx:-2] = ix[nx + 2 :]
        iy = np.arange(self.m)
        sy = iy.copy()
        for sl in (self._r_dyn, self._r_in, self._r_rate):
            w = 3 if sl is self._r_dyn else 2
            sy[sl.start : sl.stop - w] = iy[sl.start + w : sl.stop]
        return sx, sy

    def _warm_shifted(self, x: np.ndarray, y: np.ndarray) -> None:
        # The next QP is this one a step later: shift primal and dual by one stage.
        x.take(self._shift_x, out=self._xs)
        y.take(self._shift_y, out=self._ys)
        self._pending_warm = True

    def control(self, state, ref: tuple[np.ndarray, ...], u_prev) -> MpcResult:
        """One step: state (x, y, theta), ref = (x, y, theta, v, w, cos theta, sin theta) for
        k = 0..N, u_prev (v, w)."""
        xr, yr, thr, vr, wr, cr, sr = ref
        N, dt = self.p.horizon, self.p.dt
        e0 = np.array([state[0] - xr[0], state[1] - yr[0], wrap_angle(state[2] - thr[0])])
        th, v, w, c, s = thr[:N], vr[:N], wr[:N], cr[:N], sr[:N]
        residual = np.empty((N, 3))
        dv = dt * v
        residual[:, 0] = xr[:N] + dv * c - xr[1:]
        residual[:, 1] = yr[:N] + dv * s - yr[1:]
        residual[:, 2] = th + dt * w - thr[1:]
        self.update(e0, c, s, v, w, residual, np.asarray(u_prev, dtype=float))
        return self.solve(float(vr[0]), float(wr[0]))

    # -- snapshots ---------------------------------------------------------------------------

    def warm_state(self) -> dict:
        """What a fresh solver needs to go on exactly as this one (JSON data; vectors as base64).

        Normally OSQP's adaptive rho and the shifted primal/dual warm start; after failed
        solves, the rho and warm start the first one began from and the inputs of each.
        """
        if self._failed:
            rho, warm = self._failed_from
        else:
            rho, warm = self._rho, self._pending_warm
        out: dict = {"rho": rho, "warm": None}
        if warm:
            out["warm"] = {"x": floats_b64(self._xs), "y": floats_b64(self._ys)}
        if self._failed:
            out["failed"] = [[floats_b64(np.asarray(a, dtype=float).ravel()) for a in args] for args in self._failed]
        return out

    @staticmethod
    def read_warm_state(r: Reader, params: MpcParams) -> dict:
        """A `warm_state()` read back from a snapshot and checked against `params`' sizes."""
        N = params.horizon
        n, m = 3 * (N + 1) + 2 * N, 3 + 7 * N
        rho = r["rho"].float()
        if not rho > 0:
            raise r["rho"].error(f"must be positive, got {rho}")
        out: dict = {"rho": rho, "warm": None}
        if not r["warm"].is_null:
            w = r["warm"]
            w["x"].array(n), w["y"].array(m)
            out["warm"] = {"x": w["x"].str(), "y": w["y"].str()}
        if r.has("failed"):
            out["failed"] = []
            for item in r["failed"].list():
                fields = item.list(len(_UPDATE_SIZES))
                for f, size in zip(fields, _UPDATE_SIZES):
                    f.array(size(N))
                out["failed"].append([f.str() for f in fields])
        return out

    @classmethod
    def restored(cls, params: MpcParams, warm: dict, fast: bool = True) -> LtvMpc:
        """A controller that goes on where the one whose (checked) `warm_state()` this is left off."""
        mpc = cls(params, fast)
        rho = warm["rho"]
        if rho != mpc._rho:
            mpc.solver._solver.update_rho(rho)
            mpc._rho = float(mpc.solver._solver.get_settings().rho)
        if warm["warm"] is not None:
            mpc._xs[:] = Reader(warm["warm"]["x"]).array()
            mpc._ys[:] = Reader(warm["warm"]["y"]).array()
            mpc._pending_warm = True
        N = params.horizon
        shapes = ((3,), (N,), (N,), (N,), (N,), (N, 3), (2,))
        for fields in warm.get("failed", ()):
            args = [Reader(f).array().reshape(shape) for f, shape in zip(fields, shapes)]
            mpc.update(*args)
            if mpc.solve(float(args[3][0]), float(args[4][0])).ok:
                raise SnapshotError(
                    "snapshot: an MPC solve that failed succeeds when replayed: the warm state is not this controller's"
                )
        return mpc


# Lengths of update()'s arguments for a horizon N, in order (e0, c, s, v_ref, w_ref, residual, u_prev).
_UPDATE_SIZES = (lambda N: 3, lambda N: N, lambda N: N, lambda N: N, lambda N: N, lambda N: 3 * N, lambda N: 2)


def build_qp_loops(p: MpcParams, e0, c_ref, s_ref, v_ref, w_ref, residual, u_prev):
    """The same QP built from scratch with Python loops: (P, q, A, l, u) as scipy CSC / arrays.

    The naive baseline for the benchmark, and the independent check in the tests
    that LtvMpc's in-place updates land in the right slots. Entries that happen
    to be zero are kept, so the sparsity pattern matches LtvMpc's.
    """
    N, dt = p.horizon, p.dt
    nx, nu = 3 * (N + 1), 2 * N
    n = nx + nu
    pr, pc, pv = [], [], []
    for i in range(3):
        pr.append(i), pc.append(i), pv.append(0.0)
    for k in range(1, N + 1):
        scale = p.q_terminal if k == N else 1.0
        for i, q in enumerate((p.q_xy, p.q_xy, p.q_theta)):
            pr.append(3 * k + i), pc.append(3 * k + i), pv.append(q * scale)
    for k in range(N):
        for j, r in enumerate((p.r_v, p.r_w)):
            i = nx + 2 * k + j
            pr.append(i), pc.append(i), pv.append(r + (2.0 if k < N - 1 else 1.0) * p.r_rate)
            if k:
                pr.append(i - 2), pc.append(i), pv.append(-p.r_rate)
    P = sp.csc_matrix((pv, (pr, pc)), shape=(n, n))
    m = 3 + 3 * N + 4 * N
    ar, ac, av = [], [], []
    lo, hi = np.zeros(m), np.zeros(m)

    def put(row, col, val):
        ar.append(row)
        ac.append(col)
        av.append(val)

    for i in range(3):
        put(i, i, 1.0)
        lo[i] = hi[i] = e0[i]
    for k in range(N):
        row = 3 + 3 * k
        c, s = float(c_ref[k]), float(s_ref[k])
        for i in range(3):
            put(row + i, 3 * k + i, 1.0)
            put(row + i, 3 * (k + 1) + i, -1.0)
            lo[row + i] = hi[row + i] = -residual[k][i]
        put(row, 3 * k + 2, -dt * v_ref[k] * s)
        put(row + 1, 3 * k + 2, dt * v_ref[k] * c)
        put(row, nx + 2 * k, dt * c)
        put(row + 1, nx + 2 * k, dt * s)
        put(row + 2, nx + 2 * k + 1, dt)
    r_in, r_rate = 3 + 3 * N, 3 + 5 * N
    prev = (min(max(u_prev[0], p.v_min), p.v_max), min(max(u_prev[1], -p.w_max), p.w_max))
    for k in range(N):
        ur = (v_ref[k], w_ref[k])
        ur_prev = prev if k == 0 else (v_ref[k - 1], w_ref[k - 1])
        for j, (lim_lo, lim_hi, rate) in enumerate(
            ((p.v_min, p.v_max, p.a_max * dt), (-p.w_max, p.w_max, p.alpha_max * dt))
        ):
            put(r_in + 2 * k + j, nx + 2 * k + j, 1.0)
            lo[r_in + 2 * k + j], hi[r_in + 2 * k + j] = lim_lo - ur[j], lim_hi - ur[j]
            put(r_rate + 2 * k + j, nx + 2 * k + j, 1.0)
            if k:
                put(r_rate + 2 * k + j, nx + 2 * (k - 1) + j, -1.0)
            d = ur[j] - ur_prev[j]
            lo[r_rate + 2 * k + j], hi[r_rate + 2 * k + j] = -rate - d, rate - d
    A = sp.csc_matrix((av, (ar, ac)), shape=(m, n))
    return P, np.zeros(n), A, lo, hi
