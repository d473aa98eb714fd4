"""Robots as obstacles: their positions, headings, speeds and radii in numpy arrays.

With 50 robots every robot asks "who is near me?" each step; a Python loop over
all of them per query made that quadratic in interpreted code. Robots publish
their state here after moving (`moved`); queries are vectorised. It holds no
behaviour: what a contact means is the robot's business.
"""

from __future__ import annotations

import numpy as np

from orchestrator import fmath


class RobotIndex:
    """Slots of registered robots; a slot's state is what its robot last published."""

    def __init__(self) -> None:
        self.names: list[str] = []
        self.slot: dict[str, int] = {}
        self.x = np.zeros(0)
        self.y = np.zeros(0)
        self.th = np.zeros(0)
        self.v = np.zeros(0)
        self.r = np.zeros(0)

    def __len__(self) -> int:
        return len(self.names)

    def add(self, name: str, pose: tuple[float, float, float], radius: float, v: float = 0.0) -> int:
        """Register a robot; returns its slot."""
        self.slot[name] = len(self.names)
        self.names.append(name)
        self.x = np.append(self.x, float(pose[0]))
        self.y = np.append(self.y, float(pose[1]))
        self.th = np.append(self.th, float(pose[2]))
        self.v = np.append(self.v, float(v))
        self.r = np.append(self.r, float(radius))
        return self.slot[name]

    def moved(self, slot: int, x: float, y: float, th: float, v: float) -> None:
        """Publish a robot's new state."""
        self.x[slot], self.y[slot], self.th[slot], self.v[slot] = x, y, th, v

    def published(self, slot: int) -> tuple[float, float, float, float]:
        """(x, y, theta, v) a robot last published."""
        return float(self.x[slot]), float(self.y[slot]), float(self.th[slot]), float(self.v[slot])

    def _drop(self, mask: np.ndarray, exclude: str | None) -> np.ndarray:
        slot = self.slot.get(exclude) if exclude is not None else None
        if slot is not None:
            mask[slot] = False
        return mask

    def touching(self, x: float, y: float, radius: float, exclude: str | None = None) -> str | None:
        """The first robot (in registration order) a disc at (x, y) overlaps, or None."""
        if not self.names:
            return None
        dx, dy = self.x - x, self.y - y
        reach = self.r + radius
        hit = self._drop(dx * dx + dy * dy < reach * reach, exclude)
        return self.names[int(np.argmax(hit))] if hit.any() else None

    def any_near(self, x: float, y: float, dist: float, exclude: str | None = None, predict: float = 0.0) -> bool:
        """True if a robot (or where it will be within `predict` s) may be within `dist` of (x, y)."""
        if not self.names:
            return False
        reach = dist + self.r + (np.maximum(self.v, 0.0) * predict if predict > 0 else 0.0)
        near = self._drop((np.abs(self.x - x) < reach) & (np.abs(self.y - y) < reach), exclude)
        return bool(near.any())

    def discs_near(
        self,
        x0: float,
        y0: float,
        x1: float,
        y1: float,
        exclude: str | None = None,
        predict: float = 0.0,
        stationary_only: bool = False,
    ) -> list[tuple[float, float, float, str]]:
        """(x, y, radius, name) discs of robots that may reach the box [x0, x1] x [y0, y1]:
        each robot now and, if moving and predict > 0, where it will be in predict/2 and predict s.
        stationary_only leaves out robots that are moving."""
        if not self.names:
            return []
        reach = self.r + (np.maximum(self.v, 0.0) * predict if predict > 0 else 0.0)
        near = self._drop(
            (self.x > x0 - reach) & (self.x < x1 + reach) & (self.y > y0 - reach) & (self.y < y1 + reach), exclude
        )
        if stationary_only:
            near &= self.v == 0.0
        out = []
        for i in np.nonzero(near)[0].tolist():
            x, y, r, name = float(self.x[i]), float(self.y[i]), float(self.r[i]), self.names[i]
            out.append((x, y, r, name))
            step = float(self.v[i]) * predict
            if step > 0:
                s, c = fmath.sincos(float(self.th[i]))
                out.append((x + 0.5 * step * c, y + 0.5 * step * s, r, name))
                out.append((x + step * c, y + step * s, r, name))
        return out

    def all_discs(self, exclude: str | None = None) -> list[tuple[float, float, float]]:
        """(x, y, radius) of every robot but `exclude`."""
        keep = self._drop(np.ones(len(self.names), dtype=bool), exclude)
        return [(float(a), float(b), float(c)) for a, b, c in zip(self.x[keep], self.y[keep], self.r[keep])]
