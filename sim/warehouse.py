"""A generated warehouse for fleet-scale runs: rack banks with aisles, pick faces, drop stations, docks.

`generate_warehouse(robots)` returns an occupancy grid and a Scenario built in
code (no files): docks on a grid in the west bay (2.4 m apart, so robots can
pass between docked ones), racks east of it, drop stations along the south wall, an
operator at every pick and drop location, and enough boxes for an hour of orders.
`ops/tools/make_warehouse.py` writes it as the shipped scenario `warehouse`
(`domains/warehouse/`), which `fleet.source = "sim:warehouse"` runs.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sim.gridmap import OccupancyGrid
from sim.shapes import Pose
from sim.specs import ItemSpec, Location, OperatorSpec, RobotSpec, Scenario

WIDTH, HEIGHT = 56.0, 30.0  # interior, metres
RESOLUTION = 0.2
WALL = 0.2
RACKS_X = [15.0 + 4.0 * k for k in range(10)]  # west edge of each 1 m wide rack
RACK_BANKS = [(7.0, 14.0), (17.0, 24.0)]  # y extents; the gap is the cross aisle
DOCK_SPACING = 2.4


def _grid() -> OccupancyGrid:
    cells_w = round((WIDTH + 2 * WALL) / RESOLUTION)
    cells_h = round((HEIGHT + 2 * WALL) / RESOLUTION)
    grid = OccupancyGrid.from_array(np.zeros((cells_h, cells_w), dtype=bool), RESOLUTION, (-WALL, -WALL))
    for x0, y0, x1, y1 in [
        (-WALL, -WALL, WIDTH + WALL, 0.0),
        (-WALL, HEIGHT, WIDTH + WALL, HEIGHT + WALL),
        (-WALL, -WALL, 0.0, HEIGHT + WALL),
        (WIDTH, -WALL, WIDTH + WALL, HEIGHT + WALL),
    ]:
        grid = grid.with_rect(x0, y0, x1, y1)
    for x in RACKS_X:
        for y0, y1 in RACK_BANKS:
            grid = grid.with_rect(x, y0, x + 1.0, y1)
    return grid


def generate_warehouse(robots: int, boxes_per_pick: int = 200) -> tuple[OccupancyGrid, Scenario]:
    """The warehouse grid and a scenario with `robots` robots docked in the west bay."""
    if not 1 <= robots <= 50:
        raise ValueError(f"the generated warehouse has docks for 1..50 robots, asked for {robots}")
    locations: dict[str, Location] = {}
    for i in range(robots):  # a dock a robot: docks nobody uses would only lengthen every plan
        col, row = divmod(i, 10)
        locations[f"dock_{i + 1}"] = Location(
            f"dock_{i + 1}", "dock", Pose(1.5 + DOCK_SPACING * col, 2.5 + DOCK_SPACING * row, 0.0)
        )
    picks = []
    for k in range(len(RACKS_X) - 1):
        west_face = RACKS_X[k] + 1.0
        for j, (y0, y1) in enumerate(RACK_BANKS):
            # One face on each side of the aisle, staggered so a third robot can pass.
            for side, dx, dy in (("w", 0.8, -1.5), ("e", 2.2, 1.5)):
                name = f"pick_{k + 1}_{j + 1}{side}"
                locations[name] = Location(name, "warehouse", Pose(west_face + dx, (y0 + y1) / 2 + dy, 1.5708))
                picks.append(name)
    drops = []
    for k in range(11):
        x = 16.0 + 3.0 * k
        for y, theta, side in ((3.0, -1.5708, "s"), (27.0, 1.5708, "n")):
            name = f"drop_{side}{k + 1}"
            locations[name] = Location(name, "workstation", Pose(x, y, theta))
            drops.append(name)
    operators = tuple(
        OperatorSpec(name=f"operator_{n}", location=n, load_time=(10.0, 30.0), unload_time=(10.0, 30.0))
        for n in picks + drops
    )
    items = tuple(ItemSpec(f"box_{p}_{i}", "box", p) for p in picks for i in range(boxes_per_pick))
    scenario = Scenario(
        name=f"warehouse_{robots}",
        file=Path("<generated warehouse>"),
        map_file=Path("<generated warehouse>"),
        duration=3600.0,
        pose_period=1.0,
        locations=locations,
        robots=tuple(
            RobotSpec(f"amr_{i + 1:02d}", f"dock_{i + 1}", locations[f"dock_{i + 1}"].pose) for i in range(robots)
        ),
        operators=operators,
        items=items,
    )
    return _grid(), scenario


def pick_locations(scenario: Scenario) -> list[str]:
    return [n for n, loc in scenario.locations.items() if loc.kind == "warehouse"]


def drop_locations(scenario: Scenario) -> list[str]:
    return [n for n, loc in scenario.locations.items() if loc.kind == "workstation"]
