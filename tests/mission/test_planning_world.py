"""The planning world of one robot's mission in a fleet: what another robot carries or another mission
holds is out of reach; a robot in the way cuts nothing off."""

from __future__ import annotations

from dataclasses import replace
from types import SimpleNamespace

from orchestrator.events import ComponentsReserved, FailureDetected, InventoryChanged
from orchestrator.knowledge.world import WorldModel
from orchestrator.mission.adaptation import learn_from
from orchestrator.mission.planning_world import planning_world
from orchestrator.mission.state import MissionOrder, MissionState
from orchestrator.recovery.equivalent import find_equivalent


def test_a_box_on_another_robot_is_left_out_of_the_problem():
    world = WorldModel.lab()
    world.apply(InventoryChanged("box_ws2_01", "box", "amr_02", "workstation_2"))
    order = MissionOrder.from_payload({"order_id": "o1", "component_type": "box", "destination": "workstation_1"})
    state = MissionState(mission_id="m", robot="idmind", orders={"o1": order})
    names = {c.name: c.location for c in planning_world(world, state).components}
    assert "box_ws2_01" not in names
    assert names["box_ws2_02"] == "workstation_2"  # the rest of workstation_2's boxes are still there


def test_a_box_another_mission_holds_is_left_out_until_it_is_released():
    world = WorldModel.lab()
    world.apply(ComponentsReserved("m1", ("box_ws2_01", "box_ws2_02")))
    order = MissionOrder.from_payload({"order_id": "o1", "component_type": "box", "destination": "workstation_1"})
    state = MissionState(mission_id="m2", robot="idmind", orders={"o1": order})
    assert world.reserved_by_others("m2") == {"box_ws2_01", "box_ws2_02"}
    assert world.reserved_by_others("m1") == frozenset()
    names = {c.name for c in planning_world(world, state).components}
    assert not names & {"box_ws2_01", "box_ws2_02"} and "box_ws2_03" in names
    # the holder's own plan still sees them, and an order naming one keeps it
    own = MissionState(mission_id="m1", robot="idmind", orders={"o1": order})
    assert {"box_ws2_01", "box_ws2_02"} <= {c.name for c in planning_world(world, own).components}
    named = MissionOrder.from_payload(
        {"order_id": "o1", "component_type": "box", "component": "box_ws2_01", "destination": "workstation_1"}
    )
    state_named = MissionState(mission_id="m2", robot="idmind", orders={"o1": named})
    assert "box_ws2_01" in {c.name for c in planning_world(world, state_named).components}
    world.apply(ComponentsReserved("m1", ("box_ws2_02",)))  # a replan holds only one
    assert world.reservations() == {"box_ws2_02": ("m1",)}
    world.apply(ComponentsReserved("m1", ()))  # the mission ended
    assert world.reservations() == {}
    assert "box_ws2_01" in {c.name for c in planning_world(world, state).components}


def test_the_equivalent_task_never_picks_a_held_box_nor_counts_it_as_spare():
    world = WorldModel.lab()
    kwargs = dict(not_found_at=None, ordering_location="workstation_1")
    free = find_equivalent(world, "box", 1, (0.0, 0.0), **kwargs)
    assert free.component is not None and free.location is not None
    held = frozenset(c.name for c in world.components(type="box", location=free.location))
    busy = find_equivalent(world, "box", 1, (0.0, 0.0), exclude_components=held, **kwargs)
    assert busy.location != free.location and busy.component not in held


def test_a_move_a_robot_blocked_does_not_cut_the_destination_off():
    state = MissionState(mission_id="m", robot="idmind")
    blocked = FailureDetected(
        "m",
        "m-f1",
        "action",
        ("move_base", "dock", "workstation_2", "idmind"),
        "move_base failed",
        "PathPlanningProblem",
        "blocked by robot amr_02 for 31 s",
    )
    no_path = replace(blocked, failure_id="m-f2", detail="no path from dock to workstation_2")
    ctx = SimpleNamespace(state=state)
    learn_from(ctx, blocked)
    assert state.unreachable == {}
    learn_from(ctx, no_path)
    assert "workstation_2" in state.unreachable


def test_a_return_to_service_makes_an_aborted_missions_robot_a_candidate_again():
    from orchestrator.events import RobotServiceChanged, RobotStatusChanged

    world = WorldModel.lab()
    world.apply(RobotStatusChanged("idmind", "NonCandidateForMission", "no feasible plan"))
    assert world.robot_status("idmind") == "NonCandidateForMission"
    world.apply(RobotServiceChanged("idmind", True, "ana", "rebooted", ("m-h2",)))
    assert world.robot_status("idmind") == "CandidateForMission"
    world.apply(RobotServiceChanged("idmind", False, "ana", "wheel"))
    assert world.robot_status("idmind") == "NonCandidateForMission"


def test_an_order_naming_a_box_out_of_reach_is_lost_and_says_why():
    """What planning hands to recovery rather than to the planner: a named box another robot carries, or
    another mission reserved first; a box on this robot or free at its place is within reach."""
    from orchestrator.mission.nodes import lost_component

    world = WorldModel.lab()
    named = MissionOrder.from_payload(
        {"order_id": "o1", "component_type": "box", "component": "box_ws2_01", "destination": "workstation_1"}
    )
    state = MissionState(mission_id="m2", robot="idmind", orders={"o1": named})
    ctx = SimpleNamespace(state=state, world=world)
    assert lost_component(ctx) is None
    world.apply(ComponentsReserved("m1", ("box_ws2_01",)))
    held = lost_component(ctx)
    assert held is not None and (held.order_id, held.where) == ("o1", "workstation_2")
    assert held.symptom == "box_ws2_01 for o1 is held by mission m1, which reserved it first"
    world.apply(ComponentsReserved("m1", ()))
    world.apply(InventoryChanged("box_ws2_01", "box", "amr_02", "workstation_2"))
    carried = lost_component(ctx)
    assert carried is not None and carried.symptom == "box_ws2_01 for o1 is on amr_02, out of this robot's reach"
    world.apply(InventoryChanged("box_ws2_01", "box", "idmind", "amr_02"))
    assert lost_component(ctx) is None  # on this robot: the plan unloads it
