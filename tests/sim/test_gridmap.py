"""Occupancy grids: ROS map_server YAML/PGM/PNG load and save, transforms, inflation, edits, bad input."""

import numpy as np
import pytest
from PIL import Image

from orchestrator.resources import data_path
from sim.gridmap import FREE, OCCUPIED, UNKNOWN, MapError, OccupancyGrid


def write_map(tmp_path, pixels, **fields):
    Image.fromarray(np.asarray(pixels, dtype=np.uint8)).save(tmp_path / "m.pgm")
    meta = {
        "image": "m.pgm",
        "resolution": 0.5,
        "origin": "[1.0, 2.0, 0.0]",
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
    }
    meta.update(fields)
    text = "".join(f"{k}: {v}\n" for k, v in meta.items() if v is not None)
    (tmp_path / "m.yaml").write_text(text)
    return tmp_path / "m.yaml"


def test_load_follows_ros_convention_origin_is_lower_left_and_row_zero_is_top(tmp_path):
    # 2 rows x 3 cols image: top row black (occupied) at the left, grey unknown in the middle.
    pixels = [[0, 205, 254], [254, 254, 254]]
    grid = OccupancyGrid.load(write_map(tmp_path, pixels))
    assert grid.shape == (2, 3)
    # state row 0 is the image's bottom row
    assert grid.state[0].tolist() == [FREE, FREE, FREE]
    assert grid.state[1].tolist() == [OCCUPIED, UNKNOWN, FREE]
    assert grid.cell_to_world(0, 0) == (1.25, 2.25)
    assert grid.world_to_cell(1.25, 2.75) == (1, 0)
    assert not grid.is_free(1.25, 2.75) and not grid.is_free(1.75, 2.75)
    assert grid.is_free(2.25, 2.75) and grid.is_free(1.1, 2.1)
    assert not grid.is_free(0.9, 2.1)  # outside the map


def test_negate_flips_the_meaning_of_pixels(tmp_path):
    grid = OccupancyGrid.load(write_map(tmp_path, [[0, 255]], negate=1))
    assert grid.state[0].tolist() == [FREE, OCCUPIED]


def test_save_and_load_round_trip_is_exact(tmp_path):
    rng = np.random.default_rng(3)
    state = rng.choice([FREE, OCCUPIED, UNKNOWN], size=(17, 23), p=[0.7, 0.2, 0.1]).astype(np.int8)
    grid = OccupancyGrid(state, 0.05, (-3.5, 1.25))
    grid.save(tmp_path / "out.yaml")
    again = OccupancyGrid.load(tmp_path / "out.yaml")
    assert again == grid
    assert (tmp_path / "out.pgm").exists()


def test_png_images_load_too(tmp_path):
    Image.fromarray(np.array([[0, 254]], dtype=np.uint8)).save(tmp_path / "m.png")
    path = write_map(tmp_path, [[0]], image="m.png")
    assert OccupancyGrid.load(path).state[0].tolist() == [OCCUPIED, FREE]


@pytest.mark.parametrize("field", ["image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh"])
def test_missing_field_names_the_file_and_the_field(tmp_path, field):
    path = write_map(tmp_path, [[254]], **{field: None})
    with pytest.raises(MapError, match=rf"m\.yaml: missing field '{field}'"):
        OccupancyGrid.load(path)


@pytest.mark.parametrize(
    "fields, message",
    [
        ({"resolution": "-1"}, "field 'resolution' must be positive"),
        ({"resolution": "fast"}, "field 'resolution' must be a number"),
        ({"origin": "[0, 0]"}, "field 'origin' must be"),
        ({"origin": "[0, 0, 0.5]"}, "rotated maps are not supported"),
        ({"negate": "2"}, "field 'negate' must be 0 or 1"),
        ({"free_thresh": "0.9"}, "free_thresh < occupied_thresh"),
        ({"image": "nope.pgm"}, "field 'image': file .*nope.pgm not found"),
        ({"mode": "scale"}, "field 'mode'"),
    ],
)
def test_bad_fields_are_reported_with_file_and_field(tmp_path, fields, message):
    with pytest.raises(MapError, match=message) as info:
        OccupancyGrid.load(write_map(tmp_path, [[254]], **fields))
    assert "m.yaml" in str(info.value)


def test_unreadable_yaml_and_missing_file_are_map_errors(tmp_path):
    (tmp_path / "bad.yaml").write_text("image: [unclosed\n")
    with pytest.raises(MapError, match="bad.yaml: not valid YAML"):
        OccupancyGrid.load(tmp_path / "bad.yaml")
    with pytest.raises(MapError, match="cannot read map file"):
        OccupancyGrid.load(tmp_path / "absent.yaml")


def test_inflation_occupies_cells_within_the_radius_of_obstacles():
    occ = np.zeros((21, 21), dtype=bool)
    occ[10, 10] = True
    grid = OccupancyGrid.from_array(occ, 0.1)
    inf = grid.inflated(0.3)
    rows, cols = np.nonzero(inf.blocked)
    dist = np.hypot(rows - 10, cols - 10) * 0.1
    assert dist.max() <= 0.3 + 0.05 + 1e-9  # measured to the obstacle cell's edge, half a cell nearer
    assert inf.blocked[10, 13] and not inf.blocked[10, 14] and not inf.blocked[13, 13]
    assert grid.inflated(0.3) is inf  # cached
    assert not grid.blocked[10, 13]  # the original is unchanged


def test_with_rect_marks_every_cell_the_rectangle_overlaps():
    grid = OccupancyGrid.from_array(np.zeros((10, 10), dtype=bool), 1.0, (0.0, 0.0))
    walled = grid.with_rect(2.5, 3.2, 4.1, 3.4)
    rows, cols = np.nonzero(walled.blocked)
    assert sorted(set(rows.tolist())) == [3] and sorted(set(cols.tolist())) == [2, 3, 4]
    assert walled.with_rect(2.5, 3.2, 4.1, 3.4, occupied=False) == grid


def test_the_shipped_lab_map_loads_with_the_semantic_locations_free():
    grid = OccupancyGrid.load(data_path("domains", "lab", "map.yaml"))
    inflated = grid.inflated(0.4)
    for xy in [(0, 0), (8, 6), (8, -6), (2, 8), (4, 3), (12, 2)]:
        assert inflated.is_free(*xy), xy
    x0, x1, y0, y1 = grid.extent
    assert x1 - x0 >= 16 and y1 - y0 >= 20
