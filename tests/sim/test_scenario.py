import math
from pathlib import Path

import pytest

from sim.gridmap import OccupancyGrid
from sim.scenario import load_scenario, shipped_scenarios
from sim.yamlspec import ScenarioError

LAB = load_scenario("lab")


def write(tmp_path: Path, text: str, name: str = "s.yaml") -> Path:
    lab = Path(LAB.file).parent
    path = tmp_path / name
    path.write_text(text.replace("MAP", str(lab / "map.yaml")), encoding="utf-8")
    return path


MINIMAL = """\
map: MAP
locations:
  dock: {kind: dock, pose: [0, 0]}
  warehouse_1: {pose: [8, 6, 1.57]}
robots:
  - {name: r1, start: dock}
"""


def test_lab_names_the_locations_of_fig_11():
    poses = {n: (loc.pose.x, loc.pose.y) for n, loc in LAB.locations.items()}
    assert poses == {
        "dock": (0.0, 0.0),
        "warehouse_1": (8.0, 6.0),
        "warehouse_2": (8.0, -6.0),
        "workstation_1": (2.0, 8.0),
        "workstation_2": (4.0, 3.0),
        "workstation_3": (12.0, 2.0),
    }
    assert LAB.robots[0].name == "idmind" and LAB.robots[0].docked


def test_lab_locations_lie_free_inside_the_room_with_margin():
    grid = OccupancyGrid.load(LAB.map_file)
    x0, x1, y0, y1 = grid.extent
    assert (round(x1 - x0, 3), round(y1 - y0, 3)) == (16.4, 20.4)  # 16 x 20 m inside 0.2 m walls
    inflated = grid.inflated(0.4)
    for loc in LAB.locations.values():
        assert inflated.is_free(loc.pose.x, loc.pose.y), loc.name


def test_workstation_2_is_nearer_than_workstation_3_from_dock_and_corridor():
    ws2, ws3 = LAB.locations["workstation_2"].pose, LAB.locations["workstation_3"].pose
    c = LAB.corridors["corridor_warehouse_1"]
    for x, y in [(0.0, 0.0), ((c.x0 + c.x1) / 2, c.y0)]:
        assert math.dist((x, y), (ws2.x, ws2.y)) < math.dist((x, y), (ws3.x, ws3.y))


def test_inventory_holds_table_3_counts_and_case_4_1_lacks_box_1():
    def boxes(s, loc):
        return sum(1 for i in s.items if i.location == loc and i.type == "box")

    assert [boxes(LAB, w) for w in ("workstation_1", "workstation_2", "workstation_3")] == [5, 15, 10]
    case = load_scenario("case_4_1")
    assert boxes(case, "warehouse_1") == 0 and case.catalogue["box_1"] == "box"
    assert [i.id for i in case.items if i.location == "warehouse_2"] == [f"cylinder_{n}" for n in range(1, 6)]
    assert [i.id for i in case.items if i.location == "workstation_2"][:2] == ["box_ws2_01", "box_ws2_02"]


def test_case_files_inherit_the_base_sections():
    case = load_scenario("case_4_2")
    assert case.name == "case_4_2" and case.locations == LAB.locations
    assert [f.type for f in case.faults] == ["move_wall"]
    assert {"lab", "case_4_1", "case_4_2"} <= set(shipped_scenarios())


def test_minimal_scenario_defaults(tmp_path):
    s = load_scenario(write(tmp_path, MINIMAL))
    assert s.name == "s" and s.locations["warehouse_1"].kind == "warehouse"
    assert s.duration == 3600.0 and s.faults == () and s.scripts == {}


@pytest.mark.parametrize(
    "addition, line, needle",
    [
        ("operators:\n  - {name: o, location: warehouse_9}\n", 8, "unknown location 'warehouse_9'"),
        ("faults:\n  - {at: 3, type: earthquake}\n", 8, "unknown fault type 'earthquake'"),
        ("faults:\n  - {at: 3, type: drain_battery, robot: r1}\n", 8, "missing field 'level'"),
        ("faults:\n  - {at: 3, type: network_outage, robot: r9, duration: 5}\n", 8, "unknown robot 'r9'"),
        ("inventory:\n  warehouse_7:\n    - {type: box}\n", 8, "unknown location 'warehouse_7'"),
        ("scripts:\n  r1:\n    - {action: fly}\n", 9, "unknown action 'fly'"),
        ("scripts:\n  r1:\n    - {action: move_base, source: dock}\n", 9, "missing field 'destination'"),
        ("speed: 3\n", 7, "unknown field 'speed'"),
        ("faults:\n  - {at: 3, type: remove_obstacle, obstacle: ghost}\n", 8, "unknown obstacle 'ghost'"),
        ("orders:\n  - {id: o1, component_type: box, destination: moon}\n", 8, "unknown location 'moon'"),
        (
            "orders:\n  - {id: o1, component_type: box, destination: dock, priority: Urgent}\n",
            8,
            "expected one of: HighPriority, LowPriority",
        ),
        ("orders:\n  - {id: o1, destination: dock}\n", 8, "missing field 'component_type'"),
        (
            "orders:\n  - {id: o1, component_type: box, destination: dock, on: arrival}\n",
            8,
            "expected one of: failure, got 'arrival'",
        ),
    ],
)
def test_bad_scenario_names_file_line_and_field(tmp_path, addition, line, needle):
    path = write(tmp_path, MINIMAL + addition)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    message = str(info.value)
    assert message.startswith(f"{path}:{line}:"), message
    assert needle in message


def test_missing_top_level_field_is_named(tmp_path):
    path = write(tmp_path, "map: MAP\nlocations:\n  dock: {pose: [0, 0]}\n")
    with pytest.raises(ScenarioError, match=r"missing field 'robots'"):
        load_scenario(path)


def test_bad_pose_and_yaml_syntax_are_located(tmp_path):
    with pytest.raises(ScenarioError, match=r":3: locations.dock.pose\[1\]: expected a number"):
        load_scenario(write(tmp_path, "map: MAP\nlocations:\n  dock: {pose: [0, north]}\nrobots: []\n"))
    with pytest.raises(ScenarioError, match=r"s.yaml:2: invalid YAML"):
        load_scenario(write(tmp_path, "map: MAP\nlocations: {dock: : 0}\nrobots: []\n"))


def test_unknown_scenario_name_lists_the_shipped_ones():
    with pytest.raises(ScenarioError, match=r"not a shipped name .*case_4_1"):
        load_scenario("no_such_scenario")


def test_people_and_obstacles_sections_reach_the_world(tmp_path):
    from sim.fleet import Fleet

    text = MINIMAL + (
        "obstacles:\n  crate: {rect: [3, 3, 4, 4]}\n"
        "people:\n  - {name: ana, waypoints: [[1, 1], [5, 1]], speed: 0.5, loop: true}\n"
    )
    s = load_scenario(write(tmp_path, text))
    assert s.people[0].waypoints == ((1.0, 1.0), (5.0, 1.0)) and s.people[0].loop
    fleet = Fleet(s, 0)
    assert set(fleet.world.movables) == {"crate"} and set(fleet.world.people) == {"ana"}
    assert fleet.world.people["ana"].position(4.0) == (3.0, 1.0)


def test_robot_params_must_be_fields_of_robot_params(tmp_path):
    import dataclasses

    from sim.robot import RobotParams
    from sim.scenario import ROBOT_PARAMS

    assert set(ROBOT_PARAMS) <= {f.name for f in dataclasses.fields(RobotParams)}
    text = MINIMAL.replace("{name: r1, start: dock}", "{name: r1, start: dock, params: {warp: 9}}")
    with pytest.raises(ScenarioError, match=r":6: robots\[0\].params.warp: unknown robot parameter"):
        load_scenario(write(tmp_path, text))


def test_case_orders_have_the_shape_of_goal_accepted():
    (first,) = load_scenario("case_4_1").orders
    assert first.as_order() == {
        "order_id": "order_1",
        "component_type": "box",
        "destination": "workstation_1",
        "quantity": 1,
        "priority": "HighPriority",
        "time_constraint": "TightSchedule",
        "component": "box_1",
    }
    box, cylinder = load_scenario("case_4_2").orders
    assert (box.priority, box.on) == ("LowPriority", None)
    assert (cylinder.on, cylinder.at, cylinder.component_type, cylinder.destination) == (
        "failure", 0.1, "cylinder", "workstation_2"
    )  # fmt: skip


def test_an_obstacle_placed_by_a_fault_can_be_removed_later(tmp_path):
    text = MINIMAL + (
        "faults:\n  - {at: 1, type: place_obstacle, obstacle: crate, rect: [1, 1, 2, 2]}\n"
        "  - {at: 5, type: remove_obstacle, obstacle: crate}\n"
    )
    assert [f.type for f in load_scenario(write(tmp_path, text)).faults] == ["place_obstacle", "remove_obstacle"]


def test_counted_components_follow_their_name_pattern(tmp_path):
    text = MINIMAL + (
        "inventory:\n  warehouse_1:\n    - {type: Box, count: 2}\n    - {type: box, count: 2, names: 'b{n:03d}'}\n"
    )
    s = load_scenario(write(tmp_path, text))
    assert [i.id for i in s.items] == ["box_warehouse_1_1", "box_warehouse_1_2", "b001", "b002"]
    bad = MINIMAL + "inventory:\n  warehouse_1:\n    - {type: box, count: 2, names: 'b{k}'}\n"
    with pytest.raises(ScenarioError, match=r":9: inventory.warehouse_1\[0\].names: a name pattern may use"):
        load_scenario(write(tmp_path, bad))


def test_committed_lab_map_is_what_the_generator_draws(tmp_path):
    import importlib.util

    tool = Path(__file__).resolve().parents[2] / "ops" / "tools" / "make_lab_map.py"
    spec = importlib.util.spec_from_file_location("make_lab_map", tool)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    module.write(tmp_path)
    lab = Path(LAB.file).parent
    for name in ("map.pgm", "map.yaml"):
        assert (tmp_path / name).read_bytes() == (lab / name).read_bytes(), name
    corridor = LAB.corridors["corridor_warehouse_1"]
    grid = OccupancyGrid.load(lab / "map.yaml")
    assert grid.is_free((corridor.x0 + corridor.x1) / 2, (corridor.y0 + corridor.y1) / 2)
    assert not grid.is_free(corridor.x0 - 0.1, 3.5) and not grid.is_free(corridor.x1 + 0.1, 3.5)


def test_empty_shelf_from_yaml_keeps_its_fault_type_and_reads_the_component_type(tmp_path):
    text = MINIMAL + (
        "faults:\n  - {at: 2, type: empty_shelf, location: warehouse_1}\n"
        "  - {at: 3, type: empty_shelf, location: warehouse_1, component_type: box}\n"
    )
    every, boxes = load_scenario(write(tmp_path, text)).faults
    assert (every.type, every.target, every.component_type) == ("empty_shelf", "warehouse_1", None)
    assert (boxes.type, boxes.target, boxes.component_type) == ("empty_shelf", "warehouse_1", "box")


def test_an_order_may_carry_its_class_and_deadline(tmp_path):
    text = MINIMAL + (
        "orders:\n  - {id: o1, component_type: box, destination: warehouse_1, order_class: urgent, deadline: 300}\n"
    )
    (order,) = load_scenario(write(tmp_path, text)).orders
    assert order.as_order() == {
        "order_id": "o1",
        "component_type": "box",
        "destination": "warehouse_1",
        "quantity": 1,
        "priority": "LowPriority",
        "time_constraint": "FlexibleSchedule",
        "order_class": "urgent",
        "deadline": 300.0,
    }


@pytest.mark.parametrize(
    "text, line, needle",
    [
        # a speed of 0 passes "a number >= 0" but no robot can drive it: refused where it is written
        (
            MINIMAL.replace("{name: r1, start: dock}", "{name: r1, start: dock, params: {v_max: 0}}"),
            6,
            "robots[0].params.v_max: must be a positive number, got 0.0",
        ),
        # PyYAML keeps the last of a repeated key: the first would be overridden without a word
        (MINIMAL.replace("  warehouse_1: {pose: [8, 6, 1.57]}", "  dock: {pose: [8, 6, 1.57]}"), 4, "duplicate key"),
        (MINIMAL.replace("[8, 6, 1.57]", "[60, 6]"), 4, "pose (60, 6) of 'warehouse_1' is outside the map"),
        (MINIMAL.replace("[8, 6, 1.57]", "[-2.1, 0]"), 4, "lies in an occupied cell of the map"),  # the lab's wall
        (MINIMAL + "walls:\n  crate: {rect: [7.5, 5.5, 8.5, 6.5]}\n", 4, "lies inside wall 'crate'"),
        # a flow mapping left open is found on the next line: both lines are named
        (MINIMAL.replace("{name: r1, start: dock}", "{name: r1, start: dock") + "orders: []\n", 7, "on line 6"),
    ],
)
def test_a_scenario_no_robot_could_run_is_refused_at_its_line(tmp_path, text, line, needle):
    path = write(tmp_path, text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    message = str(info.value)
    assert message.startswith(f"{path}:{line}:") and needle in message, message
