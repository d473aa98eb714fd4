"""The planning world of one robot's mission in a fleet: what another robot carries is out of reach."""

from __future__ import annotations

from orchestrator.events import InventoryChanged
from orchestrator.knowledge.world import WorldModel
from orchestrator.mission.planning_world import planning_world
from orchestrator.mission.state import MissionOrder, MissionState


def test_a_box_on_another_robot_is_left_out_of_the_problem():
    world = WorldModel.lab()
    world.apply(InventoryChanged("box_ws2_01", "box", "amr_02", "workstation_2"))
    order = MissionOrder.from_payload({"order_id": "o1", "component_type": "box", "destination": "workstation_1"})
    state = MissionState(mission_id="m", robot="idmind", orders={"o1": order})
    names = {c.name: c.location for c in planning_world(world, state).components}
    assert "box_ws2_01" not in names
    assert names["box_ws2_02"] == "workstation_2"  # the rest of workstation_2's boxes are still there
