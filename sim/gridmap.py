"""Occupancy grids in the ROS map_server convention: YAML + PGM/PNG image, world <-> cell transforms.

`origin` is the world pose of the lower-left pixel; image row 0 is the top of
the map, while `state` row 0 is the bottom (as in ROS's OccupancyGrid data).
Grids are immutable values: edits return new grids. Not a costmap: only free,
occupied and unknown (unknown counts as not free).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from PIL import Image, UnidentifiedImageError
from scipy import ndimage

from orchestrator.errors import ConfigurationError

FREE, OCCUPIED, UNKNOWN = 0, 100, -1
_REQUIRED = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh")


class MapError(ConfigurationError):
    """A map YAML or image is invalid; the message names the file and the field."""


class OccupancyGrid:
    """A 2-D grid of FREE / OCCUPIED / UNKNOWN cells with a resolution (m/cell) and an origin."""

    __slots__ = ("_cache", "blocked", "origin", "resolution", "state")

    def __init__(self, state: np.ndarray, resolution: float, origin: tuple[float, float]) -> None:
        if state.ndim != 2:
            raise ValueError(f"an occupancy grid is 2-D, got shape {state.shape}")
        if not resolution > 0:
            raise ValueError(f"resolution must be positive, got {resolution}")
        self.state = np.ascontiguousarray(state, dtype=np.int8)
        self.state.flags.writeable = False
        self.blocked = self.state != FREE
        self.blocked.flags.writeable = False
        self.resolution = float(resolution)
        self.origin = (float(origin[0]), float(origin[1]))
        self._cache: dict[Any, Any] = {}

    # construction -----------------------------------------------------------
    @classmethod
    def from_array(
        cls, occupied: np.ndarray, resolution: float, origin: tuple[float, float] = (0.0, 0.0)
    ) -> OccupancyGrid:
        """A grid from a boolean array (True = occupied), row 0 at the lowest y."""
        occ = np.asarray(occupied)
        if occ.dtype == np.bool_:
            state = np.where(occ, OCCUPIED, FREE).astype(np.int8)
        else:
            state = occ.astype(np.int8)
        return cls(state, resolution, origin)

    @classmethod
    def load(cls, yaml_path: str | Path) -> OccupancyGrid:
        """Load a map_server YAML and its image; MapError names the file and the bad field."""
        path = Path(yaml_path)
        try:
            meta = yaml.safe_load(path.read_text(encoding="utf-8"))
        except OSError as exc:
            raise MapError(f"{path}: cannot read map file ({exc.strerror})") from exc
        except yaml.YAMLError as exc:
            raise MapError(f"{path}: not valid YAML ({exc})") from exc
        if not isinstance(meta, dict):
            raise MapError(f"{path}: a map file is a YAML mapping with fields {', '.join(_REQUIRED)}")
        for key in _REQUIRED:
            if key not in meta:
                raise MapError(f"{path}: missing field {key!r}")
        resolution = _number(path, meta, "resolution", positive=True)
        origin = meta["origin"]
        if not (
            isinstance(origin, list)
            and len(origin) == 3
            and all(isinstance(v, int | float) and not isinstance(v, bool) for v in origin)
        ):
            raise MapError(f"{path}: field 'origin' must be [x, y, yaw], got {origin!r}")
        if origin[2] != 0:
            raise MapError(f"{path}: field 'origin' has yaw {origin[2]}; rotated maps are not supported")
        negate = meta["negate"]
        if negate not in (0, 1) or isinstance(negate, bool):
            raise MapError(f"{path}: field 'negate' must be 0 or 1, got {negate!r}")
        occ_t = _number(path, meta, "occupied_thresh")
        free_t = _number(path, meta, "free_thresh")
        if not 0 <= free_t < occ_t <= 1:
            raise MapError(
                f"{path}: need 0 <= free_thresh < occupied_thresh <= 1, "
                f"got free_thresh={free_t}, occupied_thresh={occ_t}"
            )
        mode = meta.get("mode", "trinary")
        if mode != "trinary":
            raise MapError(f"{path}: field 'mode' {mode!r} is not supported (only 'trinary')")
        if not isinstance(meta["image"], str):
            raise MapError(f"{path}: field 'image' must be a file name, got {meta['image']!r}")
        image_path = path.parent / meta["image"]
        try:
            with Image.open(image_path) as img:
                pixels = np.asarray(img.convert("L"), dtype=np.float64)
        except FileNotFoundError as exc:
            raise MapError(f"{path}: field 'image': file {image_path} not found") from exc
        except (UnidentifiedImageError, OSError) as exc:
            raise MapError(f"{path}: field 'image': {image_path} is not a readable image ({exc})") from exc
        p = pixels / 255.0 if negate else (255.0 - pixels) / 255.0
        state = np.full(p.shape, UNKNOWN, dtype=np.int8)
        state[p > occ_t] = OCCUPIED
        state[p < free_t] = FREE
        return cls(state[::-1], resolution, (origin[0], origin[1]))

    def save(self, yaml_path: str | Path) -> None:
        """Write a map_server YAML and a PGM next to it (free 254, occupied 0, unknown 205)."""
        path = Path(yaml_path)
        image_path = path.with_suffix(".pgm")
        pixels = np.full(self.state.shape, 205, dtype=np.uint8)
        pixels[self.state == FREE] = 254
        pixels[self.state == OCCUPIED] = 0
        Image.fromarray(pixels[::-1]).save(image_path)
        meta = {
            "image": image_path.name,
            "resolution": self.resolution,
            "origin": [self.origin[0], self.origin[1], 0.0],
            "negate": 0,
            "occupied_thresh": 0.65,
            "free_thresh": 0.196,
        }
        path.write_text(yaml.safe_dump(meta, sort_keys=False), encoding="utf-8")

    # geometry ---------------------------------------------------------------
    @property
    def shape(self) -> tuple[int, int]:
        return self.state.shape  # type: ignore[return-value]

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) of the mapped area in metres."""
        h, w = self.state.shape
        ox, oy = self.origin
        return ox, ox + w * self.resolution, oy, oy + h * self.resolution

    def world_to_cell(self, x: float, y: float) -> tuple[int, int]:
        """(row, col) of the cell containing world point (x, y); may lie outside the grid."""
        return (math.floor((y - self.origin[1]) / self.resolution), math.floor((x - self.origin[0]) / self.resolution))

    def cell_to_world(self, row: int, col: int) -> tuple[float, float]:
        """World coordinates of the centre of cell (row, col)."""
        return (self.origin[0] + (col + 0.5) * self.resolution, self.origin[1] + (row + 0.5) * self.resolution)

    def in_bounds(self, row: int, col: int) -> bool:
        h, w = self.state.shape
        return 0 <= row < h and 0 <= col < w

    def is_free(self, x: float, y: float) -> bool:
        """True if (x, y) lies in a FREE cell; outside the map is not free."""
        r, c = self.world_to_cell(x, y)
        return self.in_bounds(r, c) and not self.blocked[r, c]

    def free_mask(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """Vectorised is_free over arrays of points."""
        rows = np.floor((ys - self.origin[1]) / self.resolution).astype(np.intp)
        cols = np.floor((xs - self.origin[0]) / self.resolution).astype(np.intp)
        h, w = self.state.shape
        inside = (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)
        out = np.zeros(rows.shape, dtype=bool)
        out[inside] = ~self.blocked[rows[inside], cols[inside]]
        return out

    def clearance(self) -> np.ndarray:
        """Metres from each cell centre to the nearest non-free cell's edge (cached).

        The edge is taken as half a cell nearer than that cell's centre, so on a
        coarse map a robot of radius r kept at clearance > r does not touch a wall
        corner; non-free cells have clearance 0.
        """
        dist = self._cache.get("clearance")
        if dist is None:
            edt = ndimage.distance_transform_edt(~self.blocked) * self.resolution
            dist = np.maximum(edt - 0.5 * self.resolution, 0.0)
            dist.flags.writeable = False
            self._cache["clearance"] = dist
        return dist

    def clearance_padded(self) -> np.ndarray:
        """clearance() with a one-cell border of zeros, for lookups that may fall just outside."""
        pad = self._cache.get("clearance_padded")
        if pad is None:
            pad = self._cache["clearance_padded"] = np.pad(self.clearance(), 1)
        return pad

    def inflated(self, radius: float) -> OccupancyGrid:
        """A grid where every cell with clearance <= `radius` is occupied (cached)."""
        key = ("inflated", round(float(radius), 9))
        grid = self._cache.get(key)
        if grid is None:
            # 1e-9: 3.5 cells * 0.1 m may come out as 0.35000000000000003, which must count as 0.35.
            state = np.where(self.clearance() <= radius + 1e-9, OCCUPIED, FREE).astype(np.int8)
            state[self.state == UNKNOWN] = UNKNOWN
            grid = self._cache[key] = OccupancyGrid(state, self.resolution, self.origin)
        return grid

    def rect_cells(self, x0: float, y0: float, x1: float, y1: float) -> tuple[slice, slice]:
        """(row slice, col slice) of the cells overlapping the rectangle, clipped to the grid."""
        xa, xb = sorted((x0, x1))
        ya, yb = sorted((y0, y1))
        res, (ox, oy) = self.resolution, self.origin
        h, w = self.state.shape
        c0 = max(0, math.floor((xa - ox) / res))
        c1 = min(w, max(c0 + 1, math.ceil((xb - ox) / res)))
        r0 = max(0, math.floor((ya - oy) / res))
        r1 = min(h, max(r0 + 1, math.ceil((yb - oy) / res)))
        return slice(r0, r1), slice(c0, c1)

    def with_rect(self, x0: float, y0: float, x1: float, y1: float, occupied: bool = True) -> OccupancyGrid:
        """A copy with the cells overlapping the rectangle set occupied (or free)."""
        state = self.state.copy()
        state[self.rect_cells(x0, y0, x1, y1)] = OCCUPIED if occupied else FREE
        return OccupancyGrid(state, self.resolution, self.origin)

    def with_cells(self, mask: np.ndarray) -> OccupancyGrid:
        """A copy with the cells where `mask` is True set occupied."""
        state = self.state.copy()
        state[mask] = OCCUPIED
        return OccupancyGrid(state, self.resolution, self.origin)

    def __eq__(self, other: object) -> bool:
        return (
            isinstance(other, OccupancyGrid)
            and self.resolution == other.resolution
            and self.origin == other.origin
            and np.array_equal(self.state, other.state)
        )

    def __repr__(self) -> str:
        h, w = self.state.shape
        return f"OccupancyGrid({w}x{h} cells, {self.resolution} m, origin={self.origin})"


def _number(path: Path, meta: dict[str, Any], key: str, positive: bool = False) -> float:
    value = meta[key]
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise MapError(f"{path}: field {key!r} must be a number, got {value!r}")
    if positive and value <= 0:
        raise MapError(f"{path}: field {key!r} must be positive, got {value!r}")
    return float(value)
