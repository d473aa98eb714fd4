"""Defects of issue 13 found on worlds the case studies do not use, each run end to end."""

from __future__ import annotations

from orchestrator.events import OrderWithdrawn, RobotStatusChanged
from orchestrator.replay import verify
from orchestrator.runtime.cases import BOX_ORDER, CYLINDER_ORDER, CaseStudy, stock_report_missing
from orchestrator.runtime.scripts import ScheduledInput
from orchestrator.vocabulary import WORLD_STREAM
from tests.mission.helpers import events, run, scenario_file, store_at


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


def test_exclusion_2c_keeps_where_the_robot_stands_when_the_component_was_missing_elsewhere(tmp_path):
    # The robot waits at workstation_2 (unloading the cylinder) when box_1 is reported missing at
    # warehouse_1: workstation_2 is the nearest place with spare boxes and must stay a candidate.
    def report_when_at_workstation_2(event, now):
        unloading = type(event).__name__ == "ActionStarted" and event.action == "wait_until_unload"
        if unloading and event.args[0] == "workstation_2":
            return [stock_report_missing("box_1", "warehouse_1", now + 0.1)]
        return []

    case = _case(
        "ws2",
        scenario="case_4_1",
        orders=(CYLINDER_ORDER, BOX_ORDER),
        responders=(report_when_at_workstation_2,),
    )
    with store_at(tmp_path) as store:
        result = run(case, store)
        first = events(store, "ws2", "PlanProduced")[0].actions
        unload_ws2 = first.index(("wait_until_unload", "workstation_2", "cylinder_1", "idmind"))
        assert first.index(("wait_until_loading", "warehouse_1", "box_1", "idmind")) > unload_ws2
        (decision,) = events(store, "ws2", "RecoveryDecided")
        reasons = {c["location"]: c["excluded"] for c in decision.details["equivalent"]["candidates"]}
        assert reasons["workstation_2"] is None
        assert decision.details["chosen"] == "workstation_2"
        assert result.outcome == "completed" and set(result.delivered) == {"order_1", "order_2"}
        assert_replays(store)


def test_a_drained_battery_is_low_battery_caught_by_the_valid_plan_check_and_recharged_at_the_dock(tmp_path):
    scenario = scenario_file(
        tmp_path,
        "drained",
        "faults:\n  - {at: 1.0, type: drain_battery, robot: idmind, level: 0.01}\n",
        base="scenario.yaml",
    )
    with store_at(tmp_path) as store:
        result = run(_case("bat", scenario=scenario), store)
        (failure,) = events(store, "bat", "FailureDetected")
        assert (failure.source, failure.failure_kind) == ("monitor", "LowBattery")
        assert failure.task == ("undock", "idmind")  # caught before driving off
        (diagnosis,) = events(store, "bat", "FailureDiagnosed")
        assert diagnosis.taxonomy == ("LowBattery", "ResourceFailures", "TaskFailure")
        assert diagnosis.narrative == "BatteryDepleted"
        (decision,) = events(store, "bat", "RecoveryDecided")
        assert (decision.strategy, decision.rule) == ("RechargeAtDock", "Table2Rule12")
        target = decision.details["target"]
        assert decision.details["battery"] < 0.02 < target < 0.3
        moves = [(a.action, a.args) for a in events(store, "bat", "ActionStarted")]
        assert moves[:3] == [("undock", ("idmind",)), ("dock", ("idmind",)), ("undock", ("idmind",))]
        replanned = [r for r in store.read_stream("mission-bat") if r.event_type == "PlanProduced"][-1]
        docked_at = [r.sim_time for r in store.read_stream("mission-bat") if r.event_type == "ActionFinished"][1]
        assert replanned.sim_time - docked_at > 100  # it charged before planning again
        poses = [r.event.data for r in store.read_stream("robot-idmind") if r.event_type == "ObservationRecorded"]
        assert min(p["battery"] for p in poses) > 0.0  # never ran flat
        assert not events(store, "bat", "GlobalRecoveryPerformed")
        assert result.outcome == "completed" and result.delivered == ("order_1",)
        assert_replays(store)


def test_a_failure_of_a_task_whose_order_was_withdrawn_is_irrelevant_and_ignored(tmp_path):
    # A network outage fails the first move; while RepeatLastAction waits to repeat it, the order
    # that move served is withdrawn: the failure is re-diagnosed IrrelevantFailure (Table 2, rule 4).
    scenario = scenario_file(
        tmp_path,
        "withdrawn",
        "faults:\n  - {at: 4.0, type: network_outage, robot: idmind, duration: 0.3}\n",
        base="scenario.yaml",
    )
    served = {"warehouse_1": "order_1", "warehouse_2": "order_2"}

    def withdraw_the_failed_moves_order(event, now):
        if type(event).__name__ == "FailureDetected" and event.failure_id == "wd-f1":
            order_id = served[event.task[2]]
            return [ScheduledInput(now + 0.5, "mission-wd", OrderWithdrawn("wd", order_id, "client cancelled"))]
        return []

    case = _case(
        "wd", scenario=scenario, orders=(BOX_ORDER, CYLINDER_ORDER), responders=(withdraw_the_failed_moves_order,)
    )
    with store_at(tmp_path) as store:
        result = run(case, store)
        failures = events(store, "wd", "FailureDetected")
        (failure,) = failures
        assert failure.failure_kind == "NetworkOutage"
        withdrawn = served[failure.task[2]]
        first, second = events(store, "wd", "FailureDiagnosed")
        assert (first.narrative, second.narrative) == ("TemporaryIssue", "IrrelevantFailure")
        decisions = [(d.strategy, d.rule) for d in events(store, "wd", "RecoveryDecided")]
        assert decisions == [("RepeatLastAction", "Table2Rule8"), ("IgnoreFailure", "Table2Rule4")]
        reasons = [a.reason for a in events(store, "wd", "PlanAdapted")]
        assert reasons == [f"ignore the failed move_base; order {withdrawn} withdrawn (client cancelled)"]
        final = events(store, "wd", "PlanProduced")[-1].actions
        assert not any(step[0] == "wait_until_loading" and step[1] == failure.task[2] for step in final)
        (kept,) = {"order_1", "order_2"} - {withdrawn}
        assert result.outcome == "completed" and result.delivered == (kept,)
        assert_replays(store)


def test_a_box_on_board_for_a_type_order_is_not_swapped_for_another_when_the_way_is_cut_off(tmp_path):
    """An order for any box: the planner bound box_ws2_01 to it and the robot carries it when a wall cuts
    workstation_1 off. Fetching an equivalent box makes no sense (and left the one on board unwanted, to be
    put down where the robot stood); the robot asks for help with the box on board."""
    from dataclasses import replace

    from orchestrator.events import OperatorResponded

    wall = "faults:\n  - {at: 56.0, type: move_wall, wall: cardboard_warehouse_1, to: [-10.0, 5.5, 20.0, 5.9]}\n"
    scenario = scenario_file(tmp_path, "cut", wall, base="scenario.yaml")

    def abort_when_asked(event, now):
        if type(event).__name__ == "HelpRequested":
            return [ScheduledInput(now + 1.0, WORLD_STREAM, OperatorResponded(event.request_id, "abort", "tester"))]
        return []

    case = _case("typed", scenario, orders=(replace(BOX_ORDER, component=None),), responders=(abort_when_asked,))
    with store_at(tmp_path) as store:
        run(case, store)
        loads = [a for actions in (p.actions for p in events(store, "typed", "PlanProduced")) for a in actions]
        assert ("wait_until_loading", "workstation_2", "box_ws2_01", "idmind") in loads
        (failure,) = events(store, "typed", "FailureDetected")
        assert failure.failure_kind == "PathPlanningProblem" and failure.task[0] == "move_base"
        (decision,) = events(store, "typed", "RecoveryDecided")
        assert decision.strategy == "CallHelp"
        assert decision.details["not_applicable"] == {"ChangeForEquivalentTask": "does not apply here"}
        assert len(events(store, "typed", "PlanProduced")) == 1  # no plan to put the box down at the pose
        assert_replays(store)
