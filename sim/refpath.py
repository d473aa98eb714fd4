"""The reference a robot tracks: a polyline rounded by circular fillets, sampled by arc length,
with a speed profile and a time parameterisation.

`RefPath.window(index, n, dt)` gives the MPC its horizon of reference states
and inputs; `project` finds the robot's nearest sample near the last one
(O(window), not O(path)). `recipe()` is what rebuilds the identical path without the
check grid (the polyline, the fillet radius chosen at each corner, the speed limits);
`RefPath.from_recipe` does that. It does not plan or check obstacles beyond fillet clearance.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from orchestrator import fmath
from sim.gridmap import OccupancyGrid
from sim.statecodec import Reader, SnapshotError

_FILLET_RADII = (1.0, 0.6, 0.35, 0.2, 0.1)
_RECIPE_LIMITS = ("v_max", "w_max", "a_max", "a_lat", "v_start", "ds")


def _arc_points(c: np.ndarray, r: float, a0: float, sweep: float, ds: float) -> np.ndarray:
    n = max(2, math.ceil(abs(sweep) * r / ds) + 1)
    ang = a0 + np.linspace(0.0, sweep, n)
    s, co = fmath.sincos_array(ang)
    return np.column_stack((c[0] + r * co, c[1] + r * s))


def _norm(v: np.ndarray) -> float:
    return fmath.hypot(float(v[0]), float(v[1]))


def _fillet(p0, p1, p2, r, max_tangent):
    """(tangent-in point, tangent-out point, centre, start angle, sweep) of a fillet at p1, or None."""
    d0 = (p1 - p0) / _norm(p1 - p0)
    d1 = (p2 - p1) / _norm(p2 - p1)
    turn = fmath.atan2(float(d0[0] * d1[1] - d0[1] * d1[0]), float(d0[0] * d1[0] + d0[1] * d1[1]))
    if abs(turn) < 1e-6:
        return None
    t = r * fmath.tan(abs(turn) / 2.0)
    if t > max_tangent:
        return None
    a, b = p1 - d0 * t, p1 + d1 * t
    side = 1.0 if turn > 0 else -1.0
    normal = np.array([-d0[1], d0[0]]) * side
    centre = a + normal * r
    a0 = fmath.atan2(float(a[1] - centre[1]), float(a[0] - centre[0]))
    return a, b, centre, a0, turn


def round_corners(
    points: Sequence[tuple[float, float]],
    check: OccupancyGrid | None,
    ds: float,
    radii: Sequence[float | None] | None = None,
) -> tuple[np.ndarray, np.ndarray, list[float | None]]:
    """Dense (N, 2) samples of the polyline with each corner replaced by the largest fillet
    (from a fixed list) that fits the segments and keeps `check`'s free space; the
    signed curvature of each sample; and the radius chosen at each corner (None: a sharp
    corner). Given `radii` (one per corner, as returned before) it uses those instead of searching.
    """
    pts = [np.asarray(p, dtype=float) for p in points]
    pts = [p for i, p in enumerate(pts) if i == 0 or _norm(p - pts[i - 1]) > 1e-9]
    if len(pts) == 1:
        return np.array([pts[0], pts[0]]), np.zeros(2), []
    if radii is not None and len(radii) != len(pts) - 2:
        raise ValueError(f"{len(radii)} fillet radii for a polyline with {len(pts) - 2} corners")
    chunks: list[np.ndarray] = []
    curv: list[np.ndarray] = []
    chosen_radii: list[float | None] = []
    cursor = pts[0]
    for i in range(1, len(pts) - 1):
        p0, p1, p2 = pts[i - 1], pts[i], pts[i + 1]
        room_in = _norm(p1 - p0) * (0.5 if i > 1 else 1.0)
        room_out = _norm(p2 - p1) * (0.5 if i < len(pts) - 2 else 1.0)
        room_in = min(room_in, _norm(p1 - cursor))
        chosen = None
        for r in _FILLET_RADII if radii is None else (() if radii[i - 1] is None else (radii[i - 1],)):
            f = _fillet(p0, p1, p2, r, min(room_in, room_out))
            if f is None:
                if radii is not None:
                    raise ValueError(f"a fillet of radius {r} does not fit corner {i} of the polyline")
                continue
            arc = _arc_points(f[2], r, f[3], f[4], ds)
            if radii is not None or check is None or bool(check.free_mask(arc[:, 0], arc[:, 1]).all()):
                chosen = (f, arc, r)
                break
        chosen_radii.append(None if chosen is None else chosen[2])
        if chosen is None:
            end = p1
            seg = _segment(cursor, end, ds)
            chunks.append(seg)
            curv.append(np.zeros(len(seg)))
            cursor = end
            continue
        (a, b, _c, _a0, turn), arc, r = chosen
        seg = _segment(cursor, a, ds)
        chunks += [seg, arc[1:]]
        curv += [np.zeros(len(seg)), np.full(len(arc) - 1, math.copysign(1.0 / r, turn))]
        cursor = b
    seg = _segment(cursor, pts[-1], ds)
    chunks.append(seg)
    curv.append(np.zeros(len(seg)))
    xy = np.vstack([c if k == 0 else c[1:] for k, c in enumerate(chunks)])
    kappa = np.concatenate([c if k == 0 else c[1:] for k, c in enumerate(curv)])
    return xy, kappa, chosen_radii


def _segment(a: np.ndarray, b: np.ndarray, ds: float) -> np.ndarray:
    n = max(2, math.ceil(_norm(b - a) / ds) + 1)
    t = np.linspace(0.0, 1.0, n)[:, None]
    return a + t * (b - a)


class RefPath:
    """A sampled reference: arc length s, x, y, heading (unwrapped), curvature, speed, time."""

    def __init__(
        self,
        points: Sequence[tuple[float, float]],
        *,
        v_max: float,
        w_max: float,
        a_max: float,
        a_lat: float = 0.5,
        v_start: float = 0.0,
        check: OccupancyGrid | None = None,
        ds: float = 0.02,
        radii: Sequence[float | None] | None = None,
    ) -> None:
        xy, kappa, chosen = round_corners(points, check, ds, radii)
        self._recipe = {
            "points": [float(c) for p in points for c in (p[0], p[1])],
            "radii": chosen,
            "v_max": float(v_max),
            "w_max": float(w_max),
            "a_max": float(a_max),
            "a_lat": float(a_lat),
            "v_start": float(v_start),
            "ds": float(ds),
        }
        d = fmath.hypot_array(np.diff(xy[:, 0]), np.diff(xy[:, 1]))
        keep = np.concatenate(([True], d > 1e-9))
        xy, kappa = xy[keep], kappa[keep]
        if len(xy) == 1:
            xy, kappa = np.vstack([xy, xy]), np.zeros(2)
        d = fmath.hypot_array(np.diff(xy[:, 0]), np.diff(xy[:, 1]))
        self.x, self.y, self.kappa = xy[:, 0].copy(), xy[:, 1].copy(), kappa
        self.s = np.concatenate(([0.0], np.cumsum(d)))
        heading = fmath.atan2_array(np.diff(self.y), np.diff(self.x)) if len(d) else np.zeros(1)
        heading = np.concatenate((heading, heading[-1:])) if len(heading) else np.zeros(2)
        self.theta = fmath.unwrap(heading)
        self.length = float(self.s[-1])
        self.v = _speed_profile(self.s, kappa, v_max, w_max, a_max, a_lat, v_start)
        vm = np.maximum(0.5 * (self.v[1:] + self.v[:-1]), 1e-3)
        self.t = np.concatenate(([0.0], np.cumsum(d / vm)))
        self.duration = float(self.t[-1])
        self.goal = (float(self.x[-1]), float(self.y[-1]))
        sin_th, cos_th = fmath.sincos_array(self.theta)
        # Every reference quantity by path time: s(t) and x(s) share their knots, so x(s(t)) is
        # linear in t between samples and one table over t answers the MPC's whole window.
        self._offsets: tuple[tuple[int, float], np.ndarray] = ((0, 0.0), np.zeros(1))
        self._by_time = fmath.PiecewiseLinear(
            self.t, np.column_stack((self.x, self.y, self.theta, self.v, self.kappa, cos_th, sin_th, self.s))
        )

    def __len__(self) -> int:
        return len(self.s)

    def recipe(self) -> dict:
        """What `from_recipe` needs to rebuild this path bit for bit, as JSON data."""
        r = self._recipe
        return {**r, "points": list(r["points"]), "radii": list(r["radii"])}

    @staticmethod
    def read_recipe(r: Reader) -> dict:
        """A `recipe()` read back from a snapshot and checked; SnapshotError names a bad field."""
        flat = r["points"].floats()
        if not flat or len(flat) % 2:
            raise r["points"].error(f"expected x, y pairs of at least one point, got {len(flat)} numbers")
        radii = [item.opt_float() for item in r["radii"].list()]
        if len(radii) > max(0, len(flat) // 2 - 2) or any(x is not None and not x > 0 for x in radii):
            raise r["radii"].error(
                f"expected a positive radius or null for each of the polyline's corners, got {radii}"
            )
        recipe: dict = {"points": flat, "radii": radii}
        for key in _RECIPE_LIMITS:
            value = recipe[key] = r[key].float()
            if not (value >= 0 if key == "v_start" else value > 0):
                raise r[key].error(f"must be {'>= 0' if key == 'v_start' else 'positive'}, got {value}")
        return recipe

    @classmethod
    def from_recipe(cls, recipe: dict, where: str = "path recipe") -> RefPath:
        """The path a (checked) recipe describes; SnapshotError if its fillets do not fit its polyline."""
        flat = recipe["points"]
        try:
            return cls(
                list(zip(flat[0::2], flat[1::2])), radii=recipe["radii"], **{k: recipe[k] for k in _RECIPE_LIMITS}
            )
        except ValueError as exc:
            raise SnapshotError(f"{where}: {exc}") from None

    def project(self, x: float, y: float, hint: int, back: int = 25, ahead: int = 150) -> int:
        """Index of the sample nearest (x, y) among those around `hint`."""
        lo, hi = max(0, hint - back), min(len(self.s), hint + ahead)
        dx = self.x[lo:hi] - x
        dy = self.y[lo:hi] - y
        return lo + int(np.argmin(dx * dx + dy * dy))

    def cross_track(self, x: float, y: float, index: int) -> float:
        """Signed lateral distance of (x, y) from the path near sample `index` (left positive)."""
        i = min(index, len(self.s) - 2)
        ax, ay = self.x[i], self.y[i]
        tx, ty = self.x[i + 1] - ax, self.y[i + 1] - ay
        n = fmath.hypot(tx, ty) or 1.0
        return ((x - ax) * (-ty) + (y - ay) * tx) / n

    def window(self, tau: float, n: int, dt: float) -> tuple[np.ndarray, ...]:
        """Reference (x, y, theta, v, omega, cos theta, sin theta) at path times tau + k*dt,
        k = 0..n (clamped at the end). cos and sin are interpolated between samples (2 cm
        apart, so within 1e-3 of unit length on the tightest fillet), as the MPC's linearisation needs."""
        key = (n, dt)
        if self._offsets[0] != key:
            self._offsets = (key, dt * np.arange(n + 1))
        rows = self._by_time(tau + self._offsets[1])
        x, y, th, v, kappa, c, s = (rows[:, i] for i in range(7))
        return x, y, th, v, v * kappa, c, s

    def s_at(self, tau: float) -> float:
        """Arc length reached at path time tau (clamped to the path)."""
        return float(self._by_time(np.asarray([tau]))[0, 7])

    def points_ahead(self, index: int, distance: float, step: int) -> slice:
        """Slice of samples from `index` covering `distance` metres, every `step`-th."""
        end = int(np.searchsorted(self.s, self.s[index] + distance, side="right"))
        return slice(index, min(len(self.s), end + 1), step)


def _speed_profile(s, kappa, v_max, w_max, a_max, a_lat, v_start) -> np.ndarray:
    """Speed at each sample: capped by v_max, lateral acceleration and w_max on curves,
    reachable with a_max from v_start, and stopping at the end.
    """
    k = np.abs(kappa)
    with np.errstate(divide="ignore"):
        cap = np.minimum(np.where(k > 0, np.sqrt(a_lat / k), v_max), np.where(k > 0, 0.9 * w_max / k, v_max))
    cap = np.minimum(cap, v_max)
    # Smooth the cap backwards and forwards so no curve is entered faster than a_max allows.
    ds = np.diff(s)
    v = cap.copy()
    v[0] = min(v[0], max(v_start, 0.0))
    vl = v.tolist()
    dl = ds.tolist()
    two_a = 2.0 * a_max
    for i in range(1, len(vl)):
        lim = math.sqrt(vl[i - 1] * vl[i - 1] + two_a * dl[i - 1])
        if vl[i] > lim:
            vl[i] = lim
    vl[-1] = 0.0
    for i in range(len(vl) - 2, -1, -1):
        lim = math.sqrt(vl[i + 1] * vl[i + 1] + two_a * dl[i])
        if vl[i] > lim:
            vl[i] = lim
    return np.asarray(vl)
