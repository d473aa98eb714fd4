"""World geometry: the static grid plus movable boxes, scripted people and robots, and collision queries.

Positions of people are a pure function of sim time (waypoints with speeds);
boxes and walls change only when told to. The world does not step anything:
robots register themselves and publish their moves (see sim.bodies). Its own state
(edits of the static map since load, movable objects, the geometry version) is a
snapshot (`state` / `load_state`); robots and people are not part of it.
Not a physics engine: contact is circle-vs-circle, circle-vs-box, circle-vs-grid.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from orchestrator import fmath
from sim.bodies import RobotIndex
from sim.gridmap import OccupancyGrid
from sim.navfield import NavFieldCache
from sim.statecodec import Reader

Contact = tuple[str, str]  # ("fixed" | "movable" | "robot" | "person", name)
_RANK = {"fixed": 0, "movable": 1, "robot": 2, "person": 3}


class RobotBody(Protocol):
    name: str

    @property
    def pose(self) -> tuple[float, float, float]: ...

    @property
    def radius(self) -> float: ...


@dataclass(slots=True)
class Movable:
    """A box (half extents hx, hy; axis-aligned) or a disc (radius r, hx = hy = 0) at (x, y)."""

    name: str
    x: float
    y: float
    r: float = 0.0
    hx: float = 0.0
    hy: float = 0.0

    def distance(self, px: np.ndarray, py: np.ndarray) -> np.ndarray:
        """Distance from points to the object's boundary (<= 0 inside)."""
        if self.r > 0:
            return fmath.hypot_array(px - self.x, py - self.y) - self.r
        dx = np.maximum(np.abs(px - self.x) - self.hx, 0.0)
        dy = np.maximum(np.abs(py - self.y) - self.hy, 0.0)
        return fmath.hypot_array(dx, dy)


class Person:
    """A person walking a polyline; waypoints are (x, y) or (x, y, speed of the leg that starts there)."""

    def __init__(
        self, name: str, waypoints: Sequence[Sequence[float]], speed: float, start: float, radius: float, loop: bool
    ) -> None:
        if len(waypoints) < 1:
            raise ValueError(f"person {name!r}: needs at least one waypoint")
        pts = [(float(w[0]), float(w[1])) for w in waypoints]
        speeds = [float(w[2]) if len(w) > 2 else float(speed) for w in waypoints]
        if loop and len(pts) > 1:
            pts.append(pts[0])
        times = [float(start)]
        for i in range(1, len(pts)):
            sp = speeds[i - 1]
            if not sp > 0:
                raise ValueError(f"person {name!r}: speed of leg {i - 1} must be positive, got {sp}")
            times.append(times[-1] + fmath.dist(pts[i - 1], pts[i]) / sp)
        self.name, self.radius, self.loop, self.start = name, float(radius), loop, float(start)
        self._t = np.asarray(times)
        self._x = np.asarray([p[0] for p in pts])
        self._y = np.asarray([p[1] for p in pts])
        self._walk = fmath.PiecewiseLinear(self._t, np.column_stack((self._x, self._y))) if len(pts) > 1 else None

    def position(self, now: float) -> tuple[float, float]:
        """Where the person is at sim time `now` (waits at the first/last waypoint outside the walk)."""
        t = now
        period = self._t[-1] - self._t[0]
        if self.loop and period > 0 and t > self._t[0]:
            t = self._t[0] + (t - self._t[0]) % period
        if self._walk is None:
            return float(self._x[0]), float(self._y[0])
        x, y = self._walk(np.asarray([t]))[0]
        return float(x), float(y)


class World:
    """Static grid + movables + people + robots; `version` changes whenever geometry is edited."""

    def __init__(self, grid: OccupancyGrid) -> None:
        self._static = grid
        self.movables: dict[str, Movable] = {}
        self.people: dict[str, Person] = {}
        self.robots: dict[str, RobotBody] = {}
        self.bodies = RobotIndex()  # robots' published states, for vectorised queries
        self.version = 0
        self.edits: list[list[float | bool]] = []  # [x0, y0, x1, y1, occupied] applied to the loaded grid
        self._fields: dict[tuple[int, float], NavFieldCache] = {}
        self._still_grids: dict[tuple[int, float], OccupancyGrid] = {}

    @property
    def static(self) -> OccupancyGrid:
        """The current static grid (walls, shelves, injected closures)."""
        return self._static

    # editing ------------------------------------------------------------------
    def set_static_rect(self, x0: float, y0: float, x1: float, y1: float, occupied: bool = True) -> None:
        """Make a rectangle of the static map occupied (a wall moved in) or free (taken out)."""
        self._static = self._static.with_rect(x0, y0, x1, y1, occupied)
        self.edits.append([float(x0), float(y0), float(x1), float(y1), bool(occupied)])
        self.version += 1

    def close_region(self, x0: float, y0: float, x1: float, y1: float) -> None:
        """Block a rectangle, e.g. a corridor (same as set_static_rect(..., occupied=True))."""
        self.set_static_rect(x0, y0, x1, y1, True)

    def add_movable(self, name: str, x: float, y: float, radius_or_box: float | tuple[float, float]) -> None:
        """Place a movable object: a disc of that radius, or an axis-aligned (width, height) box."""
        if name in self.movables:
            raise ValueError(f"movable {name!r} already exists")
        if isinstance(radius_or_box, int | float):
            if not radius_or_box > 0:
                raise ValueError(f"movable {name!r}: radius must be positive, got {radius_or_box}")
            obj = Movable(name, float(x), float(y), r=float(radius_or_box))
        else:
            w, h = radius_or_box
            if not (w > 0 and h > 0):
                raise ValueError(f"movable {name!r}: box size must be positive, got {radius_or_box}")
            obj = Movable(name, float(x), float(y), hx=float(w) / 2, hy=float(h) / 2)
        self.movables[name] = obj
        self.version += 1

    def move_movable(self, name: str, x: float, y: float) -> None:
        """Move a movable object to (x, y)."""
        obj = self._movable(name)
        obj.x, obj.y = float(x), float(y)
        self.version += 1

    def remove_movable(self, name: str) -> None:
        """Take a movable object out of the world."""
        self._movable(name)
        del self.movables[name]
        self.version += 1

    def add_person(
        self,
        name: str,
        waypoints: Sequence[Sequence[float]],
        speed: float = 1.0,
        start: float = 0.0,
        radius: float = 0.3,
        loop: bool = False,
    ) -> None:
        """A person walking `waypoints` from sim time `start` (see Person)."""
        if name in self.people:
            raise ValueError(f"person {name!r} already exists")
        self.people[name] = Person(name, waypoints, speed, start, radius, loop)

    def add_robot(self, robot: RobotBody) -> int:
        """Register a robot so the others see it as an obstacle; returns its slot.

        The world keeps the pose (and speed `.v`, if any) given now; a robot that
        moves publishes its new state with `robot_moved(slot, x, y, theta, v)`.
        """
        if robot.name in self.robots:
            raise ValueError(f"robot {robot.name!r} already exists")
        self.robots[robot.name] = robot
        return self.bodies.add(robot.name, robot.pose, robot.radius, getattr(robot, "v", 0.0))

    def robot_moved(self, slot: int, x: float, y: float, theta: float, v: float) -> None:
        """A registered robot's new pose and speed."""
        self.bodies.moved(slot, x, y, theta, v)

    def _movable(self, name: str) -> Movable:
        try:
            return self.movables[name]
        except KeyError:
            raise KeyError(f"no movable object named {name!r}") from None

    # snapshots ----------------------------------------------------------------
    def state(self) -> dict:
        """Static-map edits, movable objects (in insertion order) and the version, as JSON data."""
        return {
            "version": self.version,
            "edits": [list(e) for e in self.edits],
            "movables": [[m.name, m.x, m.y, m.r, m.hx, m.hy] for m in self.movables.values()],
        }

    def load_state(self, r: Reader) -> None:
        """Replay a `state` on a world just built from the same grid (no edits or movables yet)."""
        if self.edits or self.movables:
            raise ValueError("load_state needs a world without edits or movables")
        for item in r["edits"].list():
            x0, y0, x1, y1, occupied = item.list(5)
            self.set_static_rect(x0.float(), y0.float(), x1.float(), y1.float(), occupied.bool())
        for item in r["movables"].list():
            name, *numbers = item.list(6)
            x, y, radius, hx, hy = (n.float() for n in numbers)
            if not ((radius > 0 and hx == hy == 0) or (radius == 0 and hx > 0 and hy > 0)):
                raise item.error("a movable is a disc (r > 0) or a box (hx, hy > 0)")
            self.movables[name.str()] = Movable(name.str(), x, y, radius, hx, hy)
        self.version = r["version"].int(min_value=len(self.edits))

    # queries ------------------------------------------------------------------
    def persistent_grid(self) -> OccupancyGrid:
        """Static cells plus movable objects: what stays put while a robot waits."""
        if not self.movables:
            return self._static
        return self._static.with_cells(self._paint(self._movable_discs(), boxes=True))

    def obstacle_grid(self, now: float, exclude_robot: str | None = None) -> OccupancyGrid:
        """Static + movable + people + other robots at `now`, as one occupancy grid."""
        mask = self._paint(self._movable_discs(), boxes=True)
        discs = [(*p.position(now), p.radius) for p in self.people.values()]
        discs += self.bodies.all_discs(exclude_robot)
        mask |= self._paint(discs, boxes=False)
        return self._static.with_cells(mask)

    def planning_grid(
        self,
        now: float,
        inflate: float,
        exclude_robot: str | None = None,
        transient: bool = True,
        near: tuple[float, float, float] | None = None,
    ) -> OccupancyGrid:
        """The obstacle grid already inflated by `inflate`: the static grid's cached inflation
        plus every object painted enlarged by `inflate` (no distance transform per call).

        transient=False leaves out people and robots (what stays put while one waits);
        near=(x, y, d) paints only the people and robots within d of (x, y).
        """
        base = self._static.inflated(inflate)
        key = (self.version, round(inflate, 9))
        if not transient and key in self._still_grids:
            return self._still_grids[key]
        discs = [(m.x, m.y, m.r + inflate) for m in self.movables.values() if m.r > 0]
        if transient:
            others = [(*p.position(now), p.radius) for p in self.people.values()]
            others += self.bodies.all_discs(exclude_robot)
            if near is not None:
                nx, ny, nd = near
                others = [o for o in others if fmath.hypot(o[0] - nx, o[1] - ny) <= nd + o[2]]
            discs += [(x, y, r + inflate) for x, y, r in others]
        grid = (
            base if not discs and not self.movables else base.with_cells(self._paint(discs, boxes=True, grow=inflate))
        )
        if not transient:
            if any(k[0] != self.version for k in self._still_grids):
                self._still_grids = {}
            self._still_grids[key] = grid
        return grid

    def persistent_path(
        self, start: tuple[float, float], goal: tuple[float, float], inflate: float
    ) -> list[tuple[float, float]] | None:
        """Shortest path on the static + movable grid inflated by `inflate` (people and robots
        ignored), from a cached tree per goal that lives until the geometry changes."""
        key = (self.version, round(inflate, 9))
        cache = self._fields.get(key)
        if cache is None:
            self._fields = {k: v for k, v in self._fields.items() if k[0] == self.version}
            cache = self._fields[key] = NavFieldCache(self.planning_grid(0.0, inflate, transient=False))
        return cache.path(start, goal)

    def _movable_discs(self) -> list[tuple[float, float, float]]:
        return [(m.x, m.y, m.r) for m in self.movables.values() if m.r > 0]

    def _paint(self, discs: list[tuple[float, float, float]], boxes: bool, grow: float = 0.0) -> np.ndarray:
        g = self._static
        mask = np.zeros(g.shape, dtype=bool)
        if boxes:
            for m in self.movables.values():
                if m.r == 0:
                    hx, hy = m.hx + grow, m.hy + grow  # square corners: a little conservative
                    mask[g.rect_cells(m.x - hx, m.y - hy, m.x + hx, m.y + hy)] = True
        for x, y, r in discs:
            rs, cs = g.rect_cells(x - r, y - r, x + r, y + r)
            rows = np.arange(rs.start, rs.stop)[:, None]
            cols = np.arange(cs.start, cs.stop)[None, :]
            cx, cy = g.cell_to_world(rows, cols)
            dx, dy = cx - x, cy - y
            mask[rs, cs] |= dx * dx + dy * dy <= r * r
        return mask

    def collision(
        self, x: float, y: float, radius: float, now: float, exclude_robot: str | None = None
    ) -> Contact | None:
        """The first thing a disc at (x, y) touches: fixed, then movable, robot, person; or None."""
        g = self._static
        r, c = g.world_to_cell(x, y)
        if not g.in_bounds(r, c) or g.clearance()[r, c] < radius:
            return ("fixed", "static map")
        for m in self.movables.values():
            if m.r > 0:
                d = fmath.hypot(x - m.x, y - m.y) - m.r
            else:
                d = fmath.hypot(max(abs(x - m.x) - m.hx, 0.0), max(abs(y - m.y) - m.hy, 0.0))
            if d < radius:
                return ("movable", m.name)
        other = self.bodies.touching(x, y, radius, exclude_robot)
        if other is not None:
            return ("robot", other)
        for p in self.people.values():
            px, py = p.position(now)
            if fmath.hypot(x - px, y - py) < radius + p.radius:
                return ("person", p.name)
        return None

    def transient_near(
        self, x: float, y: float, dist: float, now: float, exclude_robot: str | None = None, predict: float = 0.0
    ) -> bool:
        """True if a person or another robot (or where it will be in `predict` s) may be
        within `dist` of (x, y); a cheap, conservative pre-check for first_blocked."""
        if self.bodies.any_near(x, y, dist, exclude_robot, predict):
            return True
        for p in self.people.values():
            px, py = p.position(now)
            if abs(px - x) < dist + p.radius and abs(py - y) < dist + p.radius:
                return True
        return False

    def first_blocked(
        self,
        xs: np.ndarray,
        ys: np.ndarray,
        radius: float,
        now: float,
        exclude_robot: str | None = None,
        origin: tuple[float, float] | None = None,
        predict: float = 0.0,
        stationary_robots_only: bool = False,
    ) -> tuple[int, Contact] | None:
        """Index of the first point (in order) where a disc of `radius` touches something, and what.

        At the same point, fixed beats movable beats robot beats person. With
        `origin` (where the querying robot is), a robot or person only blocks points
        nearer to it than the origin is, so a robot may drive away from one it touches.
        `predict` > 0 also places each moving robot where it will be in up to that many seconds;
        `stationary_robots_only` ignores robots that are moving.
        """
        g = self._static
        rows = np.floor((ys - g.origin[1]) / g.resolution).astype(np.intp)
        cols = np.floor((xs - g.origin[0]) / g.resolution).astype(np.intp)
        h, w = g.shape
        np.clip(rows, -1, h, out=rows)
        np.clip(cols, -1, w, out=cols)
        hits = [g.clearance_padded()[rows + 1, cols + 1] < radius]
        names: list[Contact] = [("fixed", "static map")]
        # Only objects near the points' bounding box can touch them: skip the rest in Python.
        x0, x1 = float(xs.min()) - radius, float(xs.max()) + radius
        y0, y1 = float(ys.min()) - radius, float(ys.max()) + radius

        def near(x: float, y: float, r: float) -> bool:
            return x0 - r < x < x1 + r and y0 - r < y < y1 + r

        discs: list[tuple[float, float, float]] = []
        disc_names: list[Contact] = []
        for m in self.movables.values():
            if m.r > 0:
                if near(m.x, m.y, m.r):
                    discs.append((m.x, m.y, m.r))
                    disc_names.append(("movable", m.name))
            elif near(m.x, m.y, max(m.hx, m.hy)):
                hits.append(m.distance(xs, ys) < radius)
                names.append(("movable", m.name))
        n_fixed = len(discs)
        for rx, ry, rr, n in self.bodies.discs_near(x0, y0, x1, y1, exclude_robot, predict, stationary_robots_only):
            discs.append((rx, ry, rr))
            disc_names.append(("robot", n))
        for p in self.people.values():
            px, py = p.position(now)
            if near(px, py, p.radius):
                discs.append((px, py, p.radius))
                disc_names.append(("person", p.name))
        block = np.vstack(hits) if len(hits) > 1 else hits[0][None, :]
        if discs:
            d = np.asarray(discs)
            dx = xs[None, :] - d[:, 0:1]
            dy = ys[None, :] - d[:, 1:2]
            d2 = dx * dx + dy * dy
            reach = d[:, 2:3] + radius
            near = d2 < reach * reach
            if origin is not None and len(discs) > n_fixed:
                ox, oy = origin[0] - d[n_fixed:, 0:1], origin[1] - d[n_fixed:, 1:2]
                o2 = ox * ox + oy * oy
                near[n_fixed:] &= d2[n_fixed:] < o2 - 1e-12
            block = np.vstack((block, near))
            names += disc_names
        any_hit = block.any(axis=0)
        if not any_hit.any():
            return None
        first = int(np.argmax(any_hit))
        # Several things at the first point: report by kind priority, then insertion order.
        best = min(np.nonzero(block[:, first])[0].tolist(), key=lambda i: (_RANK[names[i][0]], i))
        return first, names[best]
