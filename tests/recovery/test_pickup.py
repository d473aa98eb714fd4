"""The pickup model of Eq. (1)-(2c) on the numbers of Table 3 and around them."""

from __future__ import annotations

from orchestrator.recovery.pickup import PickupCandidate, choose_pickup_location

LAB = {
    "workstation_1": (2.0, 8.0),
    "workstation_2": (4.0, 3.0),
    "workstation_3": (12.0, 2.0),
}
TABLE_3 = {"workstation_3": (10, 5), "workstation_2": (15, 10), "workstation_1": (5, 20)}


def _candidates(table=TABLE_3):
    return [PickupCandidate(loc, *LAB[loc], *table[loc]) for loc in table]


def test_case_4_1_picks_workstation_2_by_distance():
    choice = choose_pickup_location(
        _candidates(), (0.0, 0.0), 1, not_found_at="dock", ordering_location="workstation_1"
    )
    assert choice.chosen == "workstation_2"
    assert abs(choice.objective - 5.0) < 1e-6
    by_name = {c.location: c for c in choice.candidates}
    assert by_name["workstation_3"].excluded is None
    assert abs(by_name["workstation_3"].distance - 148**0.5) < 1e-9
    assert "ordering location" in by_name["workstation_1"].excluded


def test_minimum_excludes_a_location_that_cannot_spare_the_quantity():
    choice = choose_pickup_location(_candidates(), (0.0, 0.0), 6, ordering_location="workstation_1")
    assert choice.chosen is None  # ws2 spares 5, ws3 spares 5
    assert all(c.excluded for c in choice.candidates)
    choice = choose_pickup_location(_candidates(), (0.0, 0.0), 5, ordering_location="workstation_1")
    assert choice.chosen == "workstation_2"


def test_where_the_component_was_not_found_is_excluded_even_when_nearest():
    choice = choose_pickup_location(
        _candidates(),
        LAB["workstation_2"],
        1,
        not_found_at="workstation_2",
        ordering_location="workstation_1",
    )
    assert choice.chosen == "workstation_3"
    assert "not found here" in {c.location: c for c in choice.candidates}["workstation_2"].excluded


def test_the_robots_own_location_stays_a_candidate_when_the_component_was_missing_elsewhere():
    choice = choose_pickup_location(
        [*_candidates(), PickupCandidate("warehouse_1", 8.0, 6.0, 0, 0)],
        LAB["workstation_2"],
        1,
        not_found_at="warehouse_1",
        ordering_location="workstation_1",
    )
    assert choice.chosen == "workstation_2"
    by_name = {c.location: c for c in choice.candidates}
    assert by_name["workstation_2"].excluded is None
    assert "not found here" in by_name["warehouse_1"].excluded


def test_farther_robot_changes_the_choice():
    choice = choose_pickup_location(_candidates(), (13.0, 2.0), 1, ordering_location="workstation_1")
    assert choice.chosen == "workstation_3"


def test_ties_and_input_order_do_not_change_the_answer():
    a = PickupCandidate("shelf_b", 1.0, 0.0, 10, 0)
    b = PickupCandidate("shelf_a", -1.0, 0.0, 10, 0)
    first = choose_pickup_location([a, b], (0.0, 0.0))
    second = choose_pickup_location([b, a], (0.0, 0.0))
    assert first.chosen == second.chosen == "shelf_a"
    assert first.as_dict() == second.as_dict()


def test_no_candidates_is_infeasible_not_an_error():
    assert choose_pickup_location([], (0.0, 0.0)).chosen is None


def test_a_model_solved_after_another_gives_what_it_gives_alone():
    # The solver is reused between models and answers are kept per inputs: neither may leak.
    alone = choose_pickup_location(_candidates(), (13.0, 2.0), 2, ordering_location="workstation_1")
    choose_pickup_location(_candidates(), (0.0, 0.0), 6, ordering_location="workstation_1")
    choose_pickup_location([PickupCandidate("shelf_a", -1.0, 0.0, 10, 0)], (0.0, 0.0))
    after = choose_pickup_location(_candidates(), (13.0, 2.0), 2, ordering_location="workstation_1")
    assert alone.chosen == after.chosen == "workstation_3"
    assert alone.as_dict() == after.as_dict()
    cut = choose_pickup_location(
        _candidates(),
        (13.0, 2.0),
        2,
        ordering_location="workstation_1",
        unavailable={"workstation_3": "corridor closed"},
    )
    assert cut.chosen == "workstation_2"
    assert {c.location: c for c in cut.candidates}["workstation_3"].excluded == "corridor closed (2c)"
