"""Plain geometry values the scenario and the fault schedule share: a pose and a rectangle.

Only data; the occupancy grid and collision queries live in `sim.gridmap` and `sim.world`.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class Pose:
    x: float
    y: float
    theta: float = 0.0


@dataclass(frozen=True, slots=True)
class Rect:
    """An axis-aligned rectangle in metres (x0 < x1, y0 < y1)."""

    x0: float
    y0: float
    x1: float
    y1: float

    def contains(self, x: float, y: float) -> bool:
        return self.x0 <= x <= self.x1 and self.y0 <= y <= self.y1

    def as_list(self) -> list[float]:
        return [self.x0, self.y0, self.x1, self.y1]
