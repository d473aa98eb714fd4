"""A fleet's world model: the lab's own world.ttl, or one written from the scenario."""

from __future__ import annotations

from orchestrator.knowledge.bootstrap import ensure_world_loaded
from orchestrator.knowledge.scenario_world import world_for_scenario
from orchestrator.knowledge.world import WorldModel, lab_world_event
from orchestrator.store import open_store
from sim.scenario import load_scenario


def test_a_lab_scenario_uses_the_lab_world_file():
    event = world_for_scenario("lab")
    assert event.name == "lab"
    assert event.digest == lab_world_event().digest


def test_the_warehouse_world_is_written_from_its_scenario_and_holds_every_robot_place_and_box():
    scenario = load_scenario("warehouse")
    event = world_for_scenario("warehouse")
    assert event == world_for_scenario("warehouse"), "the same scenario must give the same world"
    model = WorldModel.from_turtle(event.turtle, "warehouse")
    names = {loc.name for loc in model.locations()}
    assert {n for n, loc in scenario.locations.items() if loc.kind != "waypoint"} <= names
    for robot in scenario.robots:
        state = model.robot(robot.name)
        assert state.location == robot.start
    boxes = model.components("box")
    assert sorted(c.name for c in boxes) == sorted(item.id for item in scenario.items)
    first = scenario.items[0]
    assert model.component(first.id).believed_location == first.location
    x, y = model.coordinates(first.location)
    pose = scenario.locations[first.location].pose
    assert (x, y) == (pose.x, pose.y)


def test_ensure_world_loaded_writes_the_fleet_world_once(tmp_path):
    store = open_store(f"sqlite:///{tmp_path / 'log.db'}")
    event = world_for_scenario("warehouse")
    assert ensure_world_loaded(store, world=event) is not None
    assert ensure_world_loaded(store, world=event) is None
    [record] = store.read_stream("world")
    assert record.event.digest == event.digest
