"""The lab world of Fig. 11 and the WorldModel the planner and recovery read."""

from __future__ import annotations

import math

import pytest

from orchestrator import events as ev
from orchestrator.errors import ConfigurationError
from orchestrator.knowledge.world import LISTING_1, LISTING_2, RobotState, WorldModel, lab_world_event
from tests.knowledge.histories import append_case_41

TABLE_3 = {"workstation_3": (10, 5), "workstation_2": (15, 10), "workstation_1": (5, 20)}


def test_listing_1_and_2_over_the_lab_world_answer_table_3() -> None:
    world = WorldModel.lab()
    counts = world.count_by_location("box")
    minima = world.minima("workstation")
    assert {loc: (counts[loc], minima[loc]) for loc in counts} == TABLE_3
    assert set(minima) == set(TABLE_3)


def test_listings_are_the_papers_text() -> None:
    listing_1 = LISTING_1.format(component_type="box")
    assert "?component rdf:type on:box ." in listing_1
    assert "SELECT ?location (COUNT(?component) as ?count)" in listing_1
    assert "?component on:MinimumNumberComponets ?usage ." in LISTING_2.format(location_class="workstation")


def test_locations_carry_the_paper_notes_coordinates() -> None:
    world = WorldModel.lab()
    got = {loc.name: (loc.kind, loc.x, loc.y) for loc in world.locations()}
    assert got == {
        "dock": ("docking_station", 0.0, 0.0),
        "warehouse_1": ("warehouse", 8.0, 6.0),
        "warehouse_2": ("warehouse", 8.0, -6.0),
        "workstation_1": ("workstation", 2.0, 8.0),
        "workstation_2": ("workstation", 4.0, 3.0),
        "workstation_3": ("workstation", 12.0, 2.0),
    }
    assert world.coordinates("workstation_3") == (12.0, 2.0)


def test_workstation_2_is_nearer_than_workstation_3_from_the_dock_and_warehouse_1() -> None:
    world = WorldModel.lab()
    assert world.distance("dock", "workstation_2") == pytest.approx(5.0)
    assert world.distance("idmind", "workstation_3") == pytest.approx(math.hypot(12, 2))
    for start in ("dock", "warehouse_1"):
        assert world.distance(start, "workstation_2") < world.distance(start, "workstation_3")


def test_box_1_is_expected_at_warehouse_1_but_not_counted_stock() -> None:
    world = WorldModel.lab()
    box = world.component("box_1")
    assert (box.type, box.location, box.expected_location) == ("box", None, "warehouse_1")
    assert box.believed_location == "warehouse_1"
    assert "warehouse_1" not in world.count_by_location("box")


def test_components_filter_by_type_and_location_in_name_order() -> None:
    world = WorldModel.lab()
    at_ws2 = world.components(type="box", location="workstation_2")
    assert len(at_ws2) == 15 and at_ws2[0].name == "box_ws2_01"
    assert [c.name for c in at_ws2] == sorted(c.name for c in at_ws2)
    cylinders = world.components(type="cylinder")
    assert {c.location for c in cylinders} == {"warehouse_2"}
    assert world.count_by_location("cylinder") == {"warehouse_2": 5}


def test_minimum_is_per_location_and_component_type() -> None:
    world = WorldModel.lab()
    assert world.minimum("workstation_1", "box") == 20
    assert world.minimum("workstation_3") == 5
    assert world.minimum("workstation_1", "cylinder") == 0
    assert world.minimum("warehouse_2", "cylinder") == 0
    with pytest.raises(ConfigurationError, match="no location named 'nowhere'"):
        world.minimum("nowhere")


def test_robot_state_starts_docked_at_the_dock() -> None:
    robot = WorldModel.lab().robot("idmind")
    assert (robot.location, robot.docked, robot.battery, robot.carrying, robot.status) == (
        "dock",
        True,
        1.0,
        (),
        "CandidateForMission",
    )
    with pytest.raises(ConfigurationError, match="no robot named 'r2'"):
        WorldModel.lab().robot("r2")


def test_world_events_update_counts_robot_and_status() -> None:
    world = WorldModel.lab()
    world.apply(ev.InventoryChanged("box_ws2_01", "box", None, "workstation_2"), 2)
    world.apply(ev.ObservationRecorded("sim", "carrying", {"robot": "idmind", "components": ["box_ws2_01"]}), 3)
    world.apply(
        ev.ObservationRecorded("sim", "pose", {"robot": "idmind", "location": "workstation_2", "x": 4.1, "y": 3.2}), 4
    )
    world.apply(ev.ObservationRecorded("sim", "battery", {"robot": "idmind", "level": 0.8}), 5)
    world.apply(ev.ObservationRecorded("sim", "docked", {"robot": "idmind", "docked": False}), 6)
    world.apply(ev.RobotStatusChanged("idmind", "NonCandidateForMission", "stuck"), 7)
    assert world.count_by_location("box")["workstation_2"] == 14
    robot = world.robot("idmind")
    assert (robot.location, robot.docked, robot.battery, robot.carrying, robot.status) == (
        "workstation_2",
        False,
        0.8,
        ("box_ws2_01",),
        "NonCandidateForMission",
    )
    assert world.coordinates("idmind") == (4.1, 3.2)
    world.apply(ev.InventoryChanged("box_ws2_01", "box", "workstation_1", None), 8)
    assert world.count_by_location("box")["workstation_1"] == 6
    assert world.position == 8


def test_object_not_found_observation_drops_the_expectation() -> None:
    world = WorldModel.lab()
    world.apply(
        ev.ObservationRecorded("idmind", "object_not_found", {"component": "box_1", "location": "warehouse_1"}), 2
    )
    assert world.component("box_1").believed_location is None


def test_world_from_store_follows_the_log_at_any_position(store) -> None:
    append_case_41(store)
    change = next(r for r in store.read_stream("world") if r.event_type == "InventoryChanged")
    before = WorldModel.from_store(store, up_to_position=change.position - 1)
    after = WorldModel.from_store(store)
    assert before.component("box_1").expected_location == "warehouse_1"
    assert after.component("box_1").believed_location is None
    assert after.count_by_location("box") == {loc: c for loc, (c, _) in TABLE_3.items()}


def test_world_from_store_without_a_world_says_what_to_do(db_url) -> None:
    from orchestrator.store import open_store

    with open_store(db_url) as empty, pytest.raises(ConfigurationError, match="no WorldLoaded event.*db upgrade"):
        WorldModel.from_store(empty)


def test_invalid_world_turtle_names_source_and_line() -> None:
    with pytest.raises(ConfigurationError, match=r"bad\.ttl: invalid Turtle: .*line 2 column 11"):
        WorldModel.from_turtle("@prefix on: <http://x#> .\non:a on:b .\n", "bad.ttl")


def test_lab_world_event_digest_matches_its_text() -> None:
    import hashlib

    event = lab_world_event()
    assert event.name == "lab" and event.digest == hashlib.sha256(event.turtle.encode()).hexdigest()


def test_world_from_store_folds_robot_streams_too(store) -> None:
    from orchestrator.store import ANY_VERSION

    store.append("robot-idmind", [ev.RobotStatusChanged("idmind", "NonCandidateForMission", "stuck")], ANY_VERSION)
    store.append("mission-m1", [ev.MissionAborted("m1", "x")], ANY_VERSION)
    assert WorldModel.from_store(store).robot("idmind").status == "NonCandidateForMission"
    assert WorldModel.from_store(store, up_to_position=1).robot("idmind").status == "CandidateForMission"


def test_world_from_projection_equals_world_from_store(store, tmp_path) -> None:
    from orchestrator.knowledge.projection import Projection

    append_case_41(store)
    store.append("world", [ev.ObservationRecorded("sim", "battery", {"robot": "idmind", "level": 0.5})], -1)
    with Projection(tmp_path / "p") as projection:
        projection.catch_up(store)
        from_projection = WorldModel.from_projection(projection)
    from_log = WorldModel.from_store(store)
    assert from_projection.triples() == from_log.triples()
    assert from_projection.position == store.last_position()


def test_names_with_spaces_are_encoded_alike_in_world_and_history(store, tmp_path) -> None:
    from orchestrator.knowledge.projection import Projection
    from orchestrator.knowledge.sparql import run_query

    store.append("world", [ev.InventoryChanged("odd box", "box", "workstation_1")], -1)
    world = WorldModel.from_store(store)
    assert world.component("odd box").location == "workstation_1"
    with Projection(tmp_path / "p") as projection:
        projection.catch_up(store)
        rows = run_query(
            projection.store, "SELECT ?e WHERE { ?e amr:component ?c . ?c on:hasLocation on:workstation_1 }", "csv"
        )
    assert len(rows.body.decode().splitlines()) == 2


def test_listing_parameters_must_be_class_names() -> None:
    with pytest.raises(ConfigurationError, match="not a class name"):
        WorldModel.lab().count_by_location("box . ?x ?y ?z")
    with pytest.raises(ConfigurationError, match="not a class name"):
        WorldModel.lab().minima("")


def _pose(x: float, y: float, **extra) -> ev.ObservationRecorded:
    return ev.ObservationRecorded("sim", "pose", {"robot": "idmind", "x": x, "y": y, **extra})


def test_pose_reports_keep_the_components_answer_a_move_mends_it_and_a_new_component_drops_it() -> None:
    world = WorldModel.lab()
    first = world.components()
    generation = world.answers_dropped
    for i in range(5):
        world.apply(_pose(1.0 + i, 2.0), 2 + i)
    world.apply(_pose(3.0, 4.0, location="workstation_2"), 7)  # the robot's place is no component's
    assert world.components() == first and world.answers_dropped == generation
    world.apply(ev.ObservationRecorded("idmind", "object_not_found", {"component": "box_1"}), 8)
    world.apply(ev.InventoryChanged("box_ws2_01", "box", "idmind", "workstation_2"), 9)
    assert world.component("box_1").believed_location is None
    assert world.component("box_ws2_01").location == "idmind"
    assert (world.answers_dropped, world.answers_mended) == (generation, 1)
    assert world.components() == world.copy().components()  # what the question asked again answers
    world.apply(ev.InventoryChanged("box_9", "box", "workstation_3", None), 10)  # a new component
    assert "box_9" in {c.name for c in world.components()}
    assert world.answers_dropped == generation + 1


_ROBOT = """
SELECT ?r ?loc ?docked ?battery ?status ?x ?y WHERE {
  OPTIONAL { ?r on:hasLocation ?loc }
  OPTIONAL { ?r amr:docked ?docked }
  OPTIONAL { ?r amr:batteryLevel ?battery }
  OPTIONAL { ?r amr:hasAgentStatus ?status }
  OPTIONAL { ?r amr:xCoordinate ?x ; amr:yCoordinate ?y }
}"""


def _robot_asked_of_the_graph(world: WorldModel, name: str) -> RobotState:
    from orchestrator.knowledge.terms import local_name, on

    (row,) = world.query(_ROBOT, r=on(name))
    carrying = world.query("SELECT ?r ?c WHERE { ?r amr:carries ?c } ORDER BY ?c", r=on(name))
    return RobotState(
        name=name,
        location=local_name(row["loc"]) if row.get("loc") is not None else None,
        docked=bool(row.get("docked") or False),
        battery=float(row["battery"]) if row.get("battery") is not None else None,
        carrying=tuple(local_name(r["c"]) for r in carrying),
        status=local_name(row["status"]) if row.get("status") is not None else None,
        x=float(row["x"]) if row.get("x") is not None else None,
        y=float(row["y"]) if row.get("y") is not None else None,
    )


def test_a_mended_components_answer_is_the_answer_asked_again_after_every_event_of_a_mission(tmp_path) -> None:
    from orchestrator.runtime.cases import case_4_1, run_case
    from orchestrator.store import open_store

    with open_store(f"sqlite:///{tmp_path / 'log.db'}") as store:
        run_case(case_4_1("m1"), store)
        records = store.read_all()
    world = WorldModel()
    for record in records:
        if record.stream_id == "world" or record.stream_id.startswith("robot-"):
            world.apply(record.event, record.position)
            assert world.components() == world.copy().components(), record.position
            robot = world._robot_or_none("idmind")
            assert robot is None or robot == _robot_asked_of_the_graph(world, "idmind"), record.position
    assert world.answers_mended > 0


def test_a_component_with_two_locations_is_asked_again_not_mended() -> None:
    from pyoxigraph import Triple

    from orchestrator.knowledge.terms import on
    from orchestrator.knowledge.world_delta import HAS_LOCATION, WorldDelta

    world = WorldModel.lab()
    world.components()
    box = on("box_1")
    world._apply_delta(WorldDelta(remove=((box, HAS_LOCATION),), add=(Triple(box, HAS_LOCATION, on("warehouse_1")),)))
    world._apply_delta(WorldDelta(add=(Triple(box, HAS_LOCATION, on("workstation_3")),)))  # a second one
    rows = [c for c in world.components() if c.name == "box_1"]
    assert rows == [c for c in world.copy().components() if c.name == "box_1"]
    assert sorted(c.location for c in rows) == ["warehouse_1", "workstation_3"]
    assert world.answers_mended == 0


def test_folding_reports_without_reading_in_between_ends_in_the_same_world() -> None:
    reports = [_pose(0.5 * i, 1.0, location="dock" if i % 3 else None) for i in range(8)]
    reports[4:4] = [
        ev.InventoryChanged("box_ws2_01", "box", None, "workstation_2"),
        ev.ObservationRecorded("idmind", "object_not_found", {"component": "box_1"}),
        ev.ObservationRecorded("sim", "battery", {"robot": "idmind", "level": 0.7}),
    ]
    lazy, eager = WorldModel.lab(), WorldModel.lab()
    for position, event in enumerate(reports, start=2):
        lazy.apply(event, position)
        eager.apply(event, position)
        eager.triples()  # a read writes every pending replacement
    assert lazy.triples() == eager.triples()
    assert lazy.coordinates("idmind") == (3.5, 1.0) and lazy.robot("idmind").location == "dock"


def test_the_locations_answer_follows_coordinates_of_locations_only() -> None:
    world = WorldModel.lab()
    before = world.coordinates("workstation_2")
    world.apply(_pose(7.0, 8.0), 2)
    assert world.coordinates("workstation_2") == before and world.coordinates("idmind") == (7.0, 8.0)
    # A location whose coordinates are reported (here as a robot's pose would be) moves.
    moved = ev.ObservationRecorded("sim", "pose", {"robot": "workstation_2", "x": 1.5, "y": 2.5})
    world.apply(moved, 3)
    assert world.coordinates("workstation_2") == (1.5, 2.5)


def test_a_copy_holds_the_same_world_pending_pose_reports_included_and_is_independent():
    from orchestrator.events import InventoryChanged, ObservationRecorded

    world = WorldModel.lab()
    world.apply(ObservationRecorded("sim", "pose", {"robot": "idmind", "x": 3.0, "y": 4.0}), 5)
    copy = world.copy()
    assert copy.triples() == world.triples() and copy.position == world.position
    assert (copy.robot("idmind").x, copy.robot("idmind").y) == (3.0, 4.0)
    copy.apply(InventoryChanged("box_1", "box", "workstation_2", "warehouse_1"), 6)
    assert world.component("box_1") != copy.component("box_1")


def test_a_pose_report_carries_the_battery_into_the_world_model() -> None:
    world = WorldModel.lab()
    world.apply(_pose(1.0, 2.0, theta=0.0, battery=0.42, localised=True, docked=False), 2)
    assert world.robot("idmind").battery == 0.42
    world.apply(_pose(1.5, 2.0, battery=0.01), 3)
    world.apply(_pose(2.0, 2.0, location="workstation_2", battery=0.0), 4)
    assert world.robot("idmind").battery == 0.0 and world.robot("idmind").x == 2.0


def test_a_pose_report_carries_the_docked_state_so_the_next_mission_starts_from_it() -> None:
    world = WorldModel.lab()
    assert world.robot("idmind").docked  # the lab's world file docks it
    world.apply(_pose(1.0, 2.0, battery=0.9, docked=False), 2)  # it undocked and drove off
    assert not world.robot("idmind").docked
    removed = world._removed
    for position in range(3, 13):  # standing still, undocked: docked is replaced by itself, not removed
        world.apply(_pose(1.0, 2.0, battery=0.9, docked=False), position)
        world.robot("idmind")
    # x and y go out and in again (the store keeps 1.0 as "1", so the values differ as terms); docked stays
    assert not world.robot("idmind").docked and world._removed - removed <= 2 * 10
    world.apply(_pose(0.0, 0.0, battery=0.9, docked=True), 13)
    assert world.robot("idmind").docked


def test_robot_xy_and_status_are_read_without_a_query() -> None:
    world = WorldModel.lab()
    assert world.robot_xy("idmind") is None and world.robot_status("idmind") == "CandidateForMission"
    world.apply(_pose(1.0, 2.0), 2)
    world.apply(ev.RobotStatusChanged("idmind", "NonCandidateForMission", "aborted"), 3)
    assert world.robot_xy("idmind") == (1.0, 2.0) and world.robot_status("idmind") == "NonCandidateForMission"
    assert world.battery("idmind") == 1.0  # the lab's world file gives it a full battery


def test_a_single_value_read_again_after_a_change_is_the_new_one() -> None:
    world = WorldModel.lab()
    world.apply(_pose(1.0, 2.0, battery=0.5), 2)
    world.query("SELECT ?s WHERE { ?s ?p ?o } LIMIT 1")  # writes the pending pose into the graph
    assert world.robot_xy("idmind") == (1.0, 2.0) and world.battery("idmind") == 0.5
    assert world.robot_xy("idmind") == (1.0, 2.0)  # kept: read from the graph once
    world.apply(_pose(3.0, 4.0, battery=0.25), 3)
    world.query("SELECT ?s WHERE { ?s ?p ?o } LIMIT 1")
    assert world.robot_xy("idmind") == (3.0, 4.0) and world.battery("idmind") == 0.25
    world.apply(ev.RobotStatusChanged("idmind", "NonCandidateForMission", "aborted"), 4)
    assert world.robot_status("idmind") == "NonCandidateForMission"


def test_of_two_reservations_of_one_component_the_earlier_in_the_log_keeps_it() -> None:
    world = WorldModel.lab()
    world.apply(ev.ComponentsReserved("m2", ("box_1",)), 12)
    world.apply(ev.ComponentsReserved("m1", ("box_1", "box_2")), 10)  # written before m2's, folded after
    assert world.reservations() == {"box_1": ("m1", "m2"), "box_2": ("m1",)}
    assert world.reserved_first_by_others("m2") == {"box_1": "m1"}
    assert world.reserved_first_by_others("m1") == {}
    assert world.reserved_by_others("m1") == frozenset()  # m2's later claim takes nothing from m1
    assert world.reserved_by_others("m2") == {"box_1", "box_2"}
    world.apply(ev.ComponentsReserved("m1", ()), 20)  # m1 ends: the box is m2's
    assert world.reserved_first_by_others("m2") == {} and world.reserved_by_others("m2") == frozenset()


def _reservations_asked_of_the_graph(world: WorldModel) -> dict[str, tuple[str, ...]]:
    """The reservations as one SPARQL query over the whole graph orders them (what the kept answer mends)."""
    from urllib.parse import unquote

    from orchestrator.knowledge.terms import local_name
    from orchestrator.knowledge.world import _MISSION_IRI

    held: dict[str, list[str]] = {}
    for row in world.query(
        "SELECT ?c ?m ?at WHERE { ?m amr:reserves ?c OPTIONAL { ?m amr:reservedAt ?at } } ORDER BY ?c ?at ?m"
    ):
        held.setdefault(local_name(row["c"]), []).append(unquote(str(row["m"]).removeprefix(_MISSION_IRI)))
    return {c: tuple(ms) for c, ms in held.items()}


def test_the_reservations_answer_mended_mission_by_mission_is_the_one_the_graph_gives() -> None:
    world = WorldModel.lab()
    world.reservations()
    claims = [
        ("m2", ("box_1",), 12),
        ("m1", ("box_1", "box_2"), 10),
        ("m10", ("box_2", "box_ws2_01"), 11),  # "m10" sorts before "m2" as text, 11 between 10 and 12
        ("m3", ("box_ws2_01",), 30),
        ("m2", ("box_ws2_02",), 31),  # m2 replans: its old claim is gone
        ("m1", (), 40),  # m1 ends
        ("m4 a", ("box_1",), 41),  # a mission id that is quoted in its IRI
    ]
    for mission, components, position in claims:
        world.apply(ev.ComponentsReserved(mission, components), position)
        assert world.reservations() == _reservations_asked_of_the_graph(world), (mission, position)
        assert world.reservations() == world.copy().reservations()
    assert world.reservations() == {
        "box_1": ("m4 a",),
        "box_2": ("m10",),
        "box_ws2_01": ("m10", "m3"),
        "box_ws2_02": ("m2",),
    }
    world.apply(ev.WorldLoaded("lab", lab_world_event().turtle, lab_world_event().digest), 50)  # a reset
    assert world.reservations() == {}


def test_listing_2_is_asked_again_only_when_a_minimum_or_a_type_changes() -> None:
    from pyoxigraph import Literal, Triple

    from orchestrator.knowledge.terms import XSD_INTEGER, on
    from orchestrator.knowledge.world_delta import WorldDelta

    world = WorldModel.lab()
    before = world.minima("workstation")
    reads = world.reads
    world.apply(_pose(1.0, 2.0), 2)
    world.apply(ev.InventoryChanged("box_ws2_01", "box", "idmind", "workstation_2"), 3)  # restates its type
    assert world.minima("workstation") == before and world.reads == reads  # the kept answer
    station, usage = on("workstation_2"), on("MinimumNumberComponets")
    world._apply_delta(
        WorldDelta(remove=((station, usage),), add=(Triple(station, usage, Literal("7", datatype=XSD_INTEGER)),))
    )
    assert world.minima("workstation") == {**before, "workstation_2": 7} == world.copy().minima("workstation")
    assert world.minimum("workstation_2") == 7


def test_a_world_that_took_thousands_of_pose_reports_is_rebuilt_and_stays_the_same_world() -> None:
    """Every replaced value leaves a dead quad in pyoxigraph's in-memory chains: the graph is built again
    every thousand removals, with the same quads and the same answers."""
    world, reference = WorldModel.lab(), WorldModel.lab()
    for i in range(3_000):
        world.apply(_pose(0.001 * i, 2.0, battery=1.0 - 0.0001 * i), 2 + i)
        assert world.robot("idmind").x == 0.001 * i  # a read writes the replacement (three removals)
        if i % 500 == 0:
            world.apply(ev.ComponentsReserved("m1", ("box_1",) if i % 1_000 else ()), 2 + i)
    reference.apply(_pose(0.001 * 2_999, 2.0, battery=1.0 - 0.0001 * 2_999), 3_001)
    reference.apply(ev.ComponentsReserved("m1", ("box_1",)), 2_502)  # the last claim, at i = 2,500
    assert world.rebuilds >= 8
    assert world.triples() == reference.triples()
    assert world.robot("idmind") == reference.robot("idmind")
    assert world.components() == reference.components() and world.reservations() == reference.reservations()
    world.apply(ev.WorldLoaded("lab", lab_world_event().turtle, lab_world_event().digest), 4_000)  # a reset
    assert world.triples() == WorldModel.lab().triples()
    assert world.locations() == WorldModel.lab().locations()  # the vocabulary came along


def test_a_robot_state_is_kept_until_the_world_changes() -> None:
    world = WorldModel.lab()
    first = world.robot("idmind")
    reads = world.reads
    assert world.robot("idmind") is first and world.reads == reads
    world.apply(ev.RobotStatusChanged("idmind", "NonCandidateForMission", "stuck"), 2)
    assert world.robot("idmind").status == "NonCandidateForMission" and world.reads > reads
    world.apply(_pose(1.0, 2.0, battery=0.3), 3)  # a pending value replacement, not yet in the graph
    assert (world.robot("idmind").x, world.robot("idmind").battery) == (1.0, 0.3)
    assert world.copy().robot("idmind") == world.robot("idmind")
