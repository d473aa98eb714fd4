"""The fleet's map for screens: the scenario's occupancy image as PNG, its frame, and the named locations.

The image is the scenario's map_server file (`map.yaml` and its PGM) converted once to PNG;
the frame (resolution, origin, size) lets a screen place world coordinates on it. Locations
and their coordinates are the world model's (the names goals and answers take). It reads
files only; it is no history and decides nothing.
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from PIL import Image, UnidentifiedImageError

from orchestrator.errors import ConfigurationError


@dataclass(frozen=True, slots=True)
class MapImage:
    """A map as PNG bytes with its frame: metres per pixel and the world pose of the lower-left pixel."""

    png: bytes
    width: int
    height: int
    resolution: float
    origin: tuple[float, float]


def load_map_image(yaml_path: Path) -> MapImage:
    """Read a map_server YAML and its image; ConfigurationError names the file and what is wrong."""
    try:
        meta = yaml.safe_load(yaml_path.read_text(encoding="utf-8"))
        image = yaml_path.parent / str(meta["image"])
        resolution = float(meta["resolution"])
        origin = (float(meta["origin"][0]), float(meta["origin"][1]))
        with Image.open(image) as img:
            grey = img.convert("L")
            if meta.get("negate"):
                grey = grey.point(lambda v: 255 - v)
            out = io.BytesIO()
            grey.save(out, format="PNG", optimize=True)
            width, height = grey.size
    except (OSError, yaml.YAMLError, KeyError, TypeError, ValueError, IndexError, UnidentifiedImageError) as exc:
        raise ConfigurationError(f"{yaml_path}: cannot read the map for the console ({exc})") from None
    return MapImage(out.getvalue(), width, height, resolution, origin)


def map_json(image: MapImage, locations: dict[str, tuple[str, float, float]]) -> dict[str, Any]:
    """The map's frame and every location as {name, kind, x, y}, by name."""
    return {
        "image": "/world/map.png",
        "width": image.width,
        "height": image.height,
        "resolution": image.resolution,
        "origin": list(image.origin),
        "locations": [{"name": name, "kind": kind, "x": x, "y": y} for name, (kind, x, y) in sorted(locations.items())],
    }


__all__ = ["MapImage", "load_map_image", "map_json"]
