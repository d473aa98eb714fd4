"""Portable floating-point functions: the same bits on every CPU, numpy build, libm and Python version.

Every function here is a fixed sequence of IEEE-754 operations that are correctly
rounded by definition (+, -, *, /, sqrt) or exact (abs, copysign, floor, frexp,
ldexp, comparisons), evaluated one operation at a time: CPython float arithmetic,
or one numpy ufunc per operation in the `*_array` forms, which give the same bits
as the scalar forms element by element. No FMA contraction can happen between
two Python-level operations, and nothing calls libm's transcendental functions
(glibc picks FMA or AVX2 variants of sin, exp, log, pow by CPU), numpy's
CPU-dispatched SIMD loops for them, `math.hypot`/`math.dist` (their algorithm
changed between Python releases) or BLAS. The simulator and every decision use
these; `tests/test_determinism_scan.py` flags the others.

Accuracy is a couple of units in the last place (Taylor polynomials on reduced
arguments; constants derived here from a decimal expansion of pi and ln 2 with
exact rational arithmetic), which is ample for a simulator: the point is that the
result never depends on the machine.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np

_PI_DIGITS = "3.14159265358979323846264338327950288419716939937510582097494459230781640628620899862803482534211706798"
_LN2_DIGITS = "0.69314718055994530941723212145817656807550013436025525412068000949339362196969471560586332699641868754"


def _split(value: Fraction, bits: int) -> tuple[float, Fraction]:
    """`value` rounded to a float with `bits` significant bits, and what is left over."""
    exponent = math.frexp(float(value))[1]
    scale = Fraction(2) ** (bits - exponent)
    head = Fraction(round(value * scale)) / scale
    return float(head), value - head


_PI = Fraction(_PI_DIGITS)
_PIO2 = _PI / 2
# pi/2 in three parts of 33 bits each: k * part is exact for |k| < 2**20 (Cody and Waite).
PIO2_1, _rest = _split(_PIO2, 33)
PIO2_2, _rest = _split(_rest, 33)
PIO2_3 = float(_rest)
PI = float(_PI)
PI_LO = float(_PI - Fraction(PI))
PIO2 = float(_PIO2)
PIO2_LO = float(_PIO2 - Fraction(PIO2))
PIO4 = float(_PI / 4)
TAU = float(2 * _PI)
TWO_OVER_PI = float(2 / _PI)
_LN2 = Fraction(_LN2_DIGITS)
LN2_HI, _ln2_rest = _split(_LN2, 33)
LN2_LO = float(_ln2_rest)
_SQRT_HALF = 0.70710678118654752440

# Taylor coefficients, each the float nearest the exact rational.
_SIN = tuple(float(Fraction((-1) ** k, math.factorial(2 * k + 1))) for k in range(1, 9))  # x^3 .. x^17
_COS = tuple(float(Fraction((-1) ** k, math.factorial(2 * k))) for k in range(2, 10))  # x^4 .. x^18
_ATAN = tuple(float(Fraction((-1) ** k, 2 * k + 1)) for k in range(1, 13))  # x^3 .. x^25
_LOG = tuple(float(Fraction(2, 2 * k + 1)) for k in range(1, 12))  # 2 atanh: s^3 .. s^23


def _poly(z: float, coefficients: tuple[float, ...]) -> float:
    """c0 + z (c1 + z (c2 + ...)) by Horner, the same order as `_poly_array`."""
    acc = coefficients[-1]
    for c in coefficients[-2::-1]:
        acc = c + z * acc
    return acc


def _poly_array(z: np.ndarray, coefficients: tuple[float, ...]) -> np.ndarray:
    acc = np.full_like(z, coefficients[-1])
    for c in coefficients[-2::-1]:
        acc = c + z * acc
    return acc


def _reduce(x: float) -> tuple[float, int]:
    """x = r + n pi/2 with |r| <= about pi/4, and n mod 4."""
    k = math.floor(x * TWO_OVER_PI + 0.5)
    r = ((x - k * PIO2_1) - k * PIO2_2) - k * PIO2_3
    return r, int(k) & 3


def _sin_kernel(r: float) -> float:
    z = r * r
    return r + r * z * _poly(z, _SIN)


def _cos_kernel(r: float) -> float:
    z = r * r
    return (1.0 - 0.5 * z) + z * z * _poly(z, _COS)


def sincos(x: float) -> tuple[float, float]:
    """(sin x, cos x)."""
    if not math.isfinite(x):
        return math.nan, math.nan
    r, n = _reduce(x)
    s, c = _sin_kernel(r), _cos_kernel(r)
    if n == 0:
        return s, c
    if n == 1:
        return c, -s
    if n == 2:
        return -s, -c
    return -c, s


def sin(x: float) -> float:
    return sincos(x)[0]


def cos(x: float) -> float:
    return sincos(x)[1]


def tan(x: float) -> float:
    s, c = sincos(x)
    return s / c


def _atan_unit(t: float) -> float:
    """atan t for 0 <= t <= 1: two half-angle steps bring t under tan(pi/16), then the series."""
    for _ in range(2):
        t = t / (1.0 + math.sqrt(1.0 + t * t))
    z = t * t
    return 4.0 * (t + t * z * _poly(z, _ATAN))


def atan(x: float) -> float:
    a = abs(x)
    if a != a:
        return math.nan
    v = _atan_unit(a) if a <= 1.0 else (PIO2 - _atan_unit(1.0 / a)) + PIO2_LO
    return math.copysign(v, x)


def atan2(y: float, x: float) -> float:
    """The angle of (x, y) in [-pi, pi], with math.atan2's rules for zeros and infinities."""
    if x != x or y != y:
        return math.nan
    ax, ay = abs(x), abs(y)
    if ay == 0.0:
        v = 0.0 if math.copysign(1.0, x) > 0 else PI
    elif ax == 0.0:
        v = PIO2
    elif math.isinf(ax) and math.isinf(ay):
        v = PIO4 if x > 0 else 3.0 * PIO4
    elif ay <= ax:
        v = _atan_unit(ay / ax)
        if x < 0:
            v = (PI - v) + PI_LO
    else:
        v = (PIO2 - _atan_unit(ax / ay)) + PIO2_LO
        if x < 0:
            v = PI - v
    return math.copysign(v, y)


def hypot(x: float, y: float) -> float:
    """sqrt(x^2 + y^2), without the scaling guards of math.hypot (simulator magnitudes never need them)."""
    return math.sqrt(x * x + y * y)


def dist(p, q) -> float:
    """Euclidean distance of two 2-D points."""
    return hypot(p[0] - q[0], p[1] - q[1])


def wrap(a: float) -> float:
    """An angle brought into [-pi, pi) (exact: fmod-based remainder)."""
    return (a + PI) % TAU - PI


def log(x: float) -> float:
    """Natural logarithm of a positive finite x."""
    if not (x > 0.0 and math.isfinite(x)):
        raise ValueError(f"log needs a positive finite number, got {x!r}")
    m, e = math.frexp(x)
    if m < _SQRT_HALF:
        m, e = m * 2.0, e - 1
    s = (m - 1.0) / (m + 1.0)
    z = s * s
    return e * LN2_HI + (e * LN2_LO + (2.0 * s + s * z * _poly(z, _LOG)))


def exponential(rng: np.random.Generator, mean: float) -> float:
    """A draw from the exponential distribution with `mean`, from one uniform draw of `rng`.

    `Generator.random` is exact (53 random bits scaled by a power of two); numpy's own
    `exponential` evaluates libm's log in its tail, which may differ between CPUs.
    """
    u = float(rng.random())
    return -log(1.0 - u) * mean


# -- numpy forms: one ufunc per scalar operation above, so element i equals the scalar result --


def sincos_array(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(sin x, cos x) of every element, bit-identical to `sincos` element by element."""
    x = np.asarray(x, dtype=float)
    k = np.floor(x * TWO_OVER_PI + 0.5)
    r = ((x - k * PIO2_1) - k * PIO2_2) - k * PIO2_3
    n = k.astype(np.int64) & 3
    z = r * r
    s = r + r * z * _poly_array(z, _SIN)
    c = (1.0 - 0.5 * z) + z * z * _poly_array(z, _COS)
    sin_out = np.where(n == 0, s, np.where(n == 1, c, np.where(n == 2, -s, -c)))
    cos_out = np.where(n == 0, c, np.where(n == 1, -s, np.where(n == 2, -c, s)))
    bad = ~np.isfinite(x)
    if bad.any():
        sin_out[bad] = cos_out[bad] = np.nan
    return sin_out, cos_out


def _atan_unit_array(t: np.ndarray) -> np.ndarray:
    for _ in range(2):
        t = t / (1.0 + np.sqrt(1.0 + t * t))
    z = t * t
    return 4.0 * (t + t * z * _poly_array(z, _ATAN))


def atan2_array(y: np.ndarray, x: np.ndarray) -> np.ndarray:
    """`atan2` of every pair, bit-identical to the scalar form for finite inputs."""
    y, x = np.broadcast_arrays(np.asarray(y, dtype=float), np.asarray(x, dtype=float))
    ax, ay = np.abs(x), np.abs(y)
    low = ay <= ax
    with np.errstate(divide="ignore", invalid="ignore"):
        small = _atan_unit_array(np.where(low, ay / np.where(ax == 0.0, 1.0, ax), 0.0))
        large = _atan_unit_array(np.where(low, 0.0, ax / np.where(ay == 0.0, 1.0, ay)))
    negative = x < 0
    v_low = np.where(negative, (PI - small) + PI_LO, small)
    v_high = (PIO2 - large) + PIO2_LO
    v_high = np.where(negative, PI - v_high, v_high)
    v = np.where(low, v_low, v_high)
    v = np.where(ay == 0.0, np.where(np.copysign(1.0, x) > 0, 0.0, PI), v)
    v = np.where((ax == 0.0) & (ay != 0.0), PIO2, v)
    out = np.copysign(v, y)
    bad = ~(np.isfinite(x) & np.isfinite(y))
    if bad.any():
        out[bad] = [atan2(float(b), float(a)) for a, b in zip(x[bad], y[bad])]
    return out


def hypot_array(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return np.sqrt(x * x + y * y)


def unwrap(angles: np.ndarray) -> np.ndarray:
    """Angles with jumps of more than pi between neighbours taken out (like numpy.unwrap)."""
    angles = np.asarray(angles, dtype=float)
    if len(angles) < 2:
        return angles.copy()
    step = angles[1:] - angles[:-1]
    wrapped = (step + PI) % TAU - PI
    wrapped = np.where((wrapped == -PI) & (step > 0), PI, wrapped)
    correction = np.where(np.abs(step) < PI, 0.0, wrapped - step)
    out = angles.copy()
    out[1:] += np.cumsum(correction)
    return out


def interp(x, xp: np.ndarray, fp: np.ndarray) -> np.ndarray:
    """Piecewise-linear interpolation of fp over increasing xp at x, clamped at both ends.

    fp may be 2-D (one column per quantity): every column is interpolated with one
    search. The formula is fp[j] + t (fp[j+1] - fp[j]) with t = (x - xp[j]) / (xp[j+1] - xp[j]).
    """
    x = np.asarray(x, dtype=float)
    j = np.searchsorted(xp, x, side="right") - 1
    np.clip(j, 0, len(xp) - 2, out=j)
    x0 = xp[j]
    t = (x - x0) / (xp[j + 1] - x0)
    np.clip(t, 0.0, 1.0, out=t)
    lo = fp[j]
    step = fp[j + 1] - lo
    if lo.ndim > t.ndim:
        return lo + t[..., None] * step
    return lo + t * step


class PiecewiseLinear:
    """Interpolation over fixed knots with the slopes computed once: lo + (x - x0) * slope.

    `fp` may have several columns (all interpolated with one search); x is clamped to the knots.
    Knots must not decrease; a segment of zero width has slope 0.
    """

    __slots__ = ("_columns", "_hi", "_last", "_lo", "_rows", "_xp")

    def __init__(self, xp: np.ndarray, fp: np.ndarray) -> None:
        xp = np.asarray(xp, dtype=float)
        fp = np.asarray(fp, dtype=float)
        if len(xp) < 2 or len(fp) != len(xp):
            raise ValueError(f"PiecewiseLinear needs >= 2 knots and one row per knot, got {len(xp)} and {len(fp)}")
        width = xp[1:] - xp[:-1]
        if not bool(np.all(width >= 0)):
            raise ValueError("PiecewiseLinear: knots must not decrease")
        self._xp, self._last, self._columns = xp, len(xp) - 2, fp.ndim == 2
        self._lo, self._hi = float(xp[0]), float(xp[-1])
        safe = np.where(width > 0, width, 1.0)
        table = fp if fp.ndim == 2 else fp[:, None]
        slope = np.where((width > 0)[:, None], (table[1:] - table[:-1]) / safe[:, None], 0.0)
        # Row j holds the knot's values and the slopes after it: one gather per call.
        self._rows = np.stack((table[:-1], slope), axis=1)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Values at the points x (an array; 2-D result when fp had columns)."""
        xc = np.minimum(np.maximum(x, self._lo), self._hi)
        j = np.searchsorted(self._xp, xc, side="right")
        j -= 1
        np.minimum(j, self._last, out=j)
        rows = self._rows.take(j, axis=0)
        out = rows[:, 0] + (xc - self._xp.take(j))[:, None] * rows[:, 1]
        return out if self._columns else out[:, 0]


def interp1(x: float, xp: np.ndarray, fp: np.ndarray) -> float:
    """`interp` at one point, as a float."""
    return float(interp(np.asarray([x]), xp, fp)[0])


def numeric_stack() -> dict[str, str]:
    """What this process computes with: Python, numpy, scipy and osqp versions and the platform.

    Recorded when a simulation starts; the portable rule above makes the results independent
    of the CPU, so a different stack is the first suspect when a re-run diverges.
    """
    import platform
    import sysconfig
    from importlib.metadata import version

    stack = {"python": platform.python_version(), "implementation": platform.python_implementation()}
    for package in ("numpy", "scipy", "osqp"):
        stack[package] = version(package)
    stack["platform"] = sysconfig.get_platform()
    return stack


def stack_difference(recorded: dict[str, str], running: dict[str, str] | None = None) -> str:
    """'' when the stacks agree (or none was recorded), else one line naming each difference."""
    running = running if running is not None else numeric_stack()
    if not recorded:
        return ""
    changed = [
        f"{k} {recorded.get(k, '?')} -> {running.get(k, '?')}"
        for k in sorted(set(recorded) | set(running))
        if recorded.get(k) != running.get(k)
    ]
    return f"the numeric stack differs from the recorded one ({', '.join(changed)})" if changed else ""


__all__ = [
    "PI",
    "PIO2",
    "TAU",
    "PiecewiseLinear",
    "atan",
    "atan2",
    "atan2_array",
    "cos",
    "dist",
    "exponential",
    "hypot",
    "hypot_array",
    "interp",
    "interp1",
    "log",
    "numeric_stack",
    "sin",
    "sincos",
    "sincos_array",
    "stack_difference",
    "tan",
    "unwrap",
    "wrap",
]
