"""Defects of issue 13 found on worlds the case studies do not use, each run end to end."""

from __future__ import annotations

from orchestrator.events import RobotStatusChanged
from orchestrator.replay import verify
from orchestrator.runtime.cases import BOX_ORDER, CaseStudy, stock_report_missing
from orchestrator.runtime.scripts import ScheduledInput
from orchestrator.vocabulary import WORLD_STREAM
from tests.mission.helpers import events, run, store_at


def _case(mission_id: str, scenario: str = "scenario", orders=(BOX_ORDER,), **kw) -> CaseStudy:
    return CaseStudy(
        name=mission_id, scenario=scenario, mission_id=mission_id, robot="idmind", orders=tuple(orders), **kw
    )


def assert_replays(store) -> None:
    """Every decision re-derives from the recorded inputs (`replay --verify`)."""
    reports = verify(store)
    assert reports and all(r.identical for r in reports), [r.divergence.describe() for r in reports if r.divergence]


def test_a_robot_marked_non_candidate_takes_no_mission(tmp_path):
    out_of_service = ScheduledInput(
        0.0, WORLD_STREAM, RobotStatusChanged("idmind", "NonCandidateForMission", "an earlier mission aborted")
    )
    with store_at(tmp_path) as store:
        result = run(_case("nc", inputs=(out_of_service,)), store)
        assert not events(store, "nc", "PlanProduced", "PlannerCrashed", "PlanNotFound")
        assert not events(store, "nc", "ActionStarted")
        (aborted,) = events(store, "nc", "MissionAborted")
        assert "NonCandidateForMission" in aborted.reason
        statuses = [r.event for r in store.read_stream(WORLD_STREAM) if r.event_type == "RobotStatusChanged"]
        assert [s.reason for s in statuses] == ["an earlier mission aborted"]  # not marked a second time
        assert result.outcome == "aborted"
        assert_replays(store)


def test_a_goal_for_a_component_known_missing_goes_to_recovery_not_to_the_planner(tmp_path):
    known_missing = stock_report_missing("box_1", "warehouse_1", 0.0)
    with store_at(tmp_path) as store:
        result = run(_case("lost", scenario="case_4_1", inputs=(known_missing,)), store)
        assert not events(store, "lost", "PlannerCrashed")
        (failure,) = events(store, "lost", "FailureDetected")
        assert (failure.source, failure.failure_kind) == ("planning", "ObjectNotFound")
        assert (failure.task[0], failure.task[2]) == ("wait_until_loading", "box_1")
        (decision,) = events(store, "lost", "RecoveryDecided")
        assert decision.strategy == "ChangeForEquivalentTask"
        assert decision.details["chosen"] == "workstation_2"
        (plan,) = events(store, "lost", "PlanProduced")
        assert ("wait_until_loading", "workstation_2", "box_ws2_01", "idmind") in plan.actions
        assert result.outcome == "completed" and result.delivered == ("order_1",)
        assert_replays(store)
