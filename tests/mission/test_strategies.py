"""Every recovery strategy end to end through the simulator, and running out of retries."""

from __future__ import annotations

import re

from orchestrator.events import OperatorResponded, PolicyConfigured
from orchestrator.knowledge.rules import RecoveryRules
from orchestrator.mission.state import MissionOrder
from orchestrator.runtime.cases import BOX_ORDER, CYLINDER_ORDER, CaseStudy, stock_report_missing
from orchestrator.runtime.scripts import ScheduledInput
from tests.mission.helpers import events, ontology_copy, run, scenario_file, store_at


def _case(scenario: str, mission_id: str, orders=(BOX_ORDER,), **kw) -> CaseStudy:
    return CaseStudy(
        name=mission_id, scenario=scenario, mission_id=mission_id, robot="idmind", orders=tuple(orders), **kw
    )


def _answer_every_help(action: str, after: float = 1.0):
    def respond(event, now):
        if type(event).__name__ == "HelpRequested" and "reboot" not in event.options:
            return [ScheduledInput(now + after, "world", OperatorResponded(event.request_id, action, "tester"))]
        return []

    return respond


def _rules_with(tmp_path, rule: str, strategy: str) -> RecoveryRules:
    folder = ontology_copy(tmp_path)
    rules = folder / "rules.ttl"
    text = rules.read_text()
    pattern = re.compile(rf"(amr:{rule} a .*?amr:recommendsStrategy )amr:\w+", re.S)
    assert pattern.search(text), rule
    rules.write_text(pattern.sub(rf"\1amr:{strategy}", text, count=1))
    return RecoveryRules.load(sorted(folder.glob("*.ttl")))


def test_repeat_last_action_after_a_network_outage(tmp_path):
    scenario = scenario_file(
        tmp_path,
        "outage",
        "faults:\n  - {at: 4.0, type: network_outage, robot: idmind, duration: 1.0}\n",
        base="scenario.yaml",
    )
    with store_at(tmp_path) as store:
        result = run(_case(scenario, "rep"), store)
        (failure,) = events(store, "rep", "FailureDetected")
        assert failure.failure_kind == "NetworkOutage"
        (diagnosis,) = events(store, "rep", "FailureDiagnosed")
        assert diagnosis.narrative == "TemporaryIssue"
        (decision,) = events(store, "rep", "RecoveryDecided")
        assert (decision.strategy, decision.rule) == ("RepeatLastAction", "Table2Rule8")
        repaired = events(store, "rep", "PlanProduced")[1]
        assert repaired.planner == "amrorch-plan-repair"
        assert repaired.actions[0] == ("move_base", "dock", "warehouse_1", "idmind")
        assert result.outcome == "completed" and result.delivered == ("order_1",)


def test_call_help_when_no_equivalent_exists_and_the_operator_aborts(tmp_path):
    six = MissionOrder("order_1", "workstation_1", "box", "box_1", 6, "HighPriority", "TightSchedule")
    case = _case(
        "case_4_1",
        "help",
        orders=(six,),
        inputs=(stock_report_missing("box_1", "warehouse_1", 0.1),),
        responders=(_answer_every_help("abort"),),
    )
    with store_at(tmp_path) as store:
        result = run(case, store)
        (diagnosis,) = events(store, "help", "FailureDiagnosed")
        assert (diagnosis.narrative, diagnosis.resources) == ("LackOfResources", "ResourcesNotAvailable")
        (decision,) = events(store, "help", "RecoveryDecided")
        assert (decision.strategy, decision.rule) == ("CallHelp", "Table2Rule6")
        assert all(c["excluded"] for c in decision.details["equivalent"]["candidates"])
        help_requests = events(store, "help", "HelpRequested")
        assert help_requests[0].request_id == "help-h1"
        assert not events(store, "help", "GlobalRecoveryPerformed")  # a human's abort is final
        (aborted,) = events(store, "help", "MissionAborted")
        assert "aborted the mission" in aborted.reason
        assert result.outcome == "aborted"


def test_call_help_answered_partial_fetches_that_many_of_the_type_when_the_named_box_is_lost(tmp_path):
    six = MissionOrder("order_1", "workstation_1", "box", "box_1", 6, "HighPriority", "TightSchedule")

    def partial_three(event, now):
        if type(event).__name__ == "HelpRequested" and "reboot" not in event.options:
            return [ScheduledInput(now + 1.0, "world", OperatorResponded(event.request_id, "partial", "tester", 3))]
        return []

    case = _case("case_4_1", "part", orders=(six,), responders=(partial_three,))
    with store_at(tmp_path) as store:
        result = run(case, store)
        assert [d.strategy for d in events(store, "part", "RecoveryDecided")] == ["CallHelp"]
        finished = events(store, "part", "ActionFinished")
        loaded = [a.args[1] for a in finished if a.action == "wait_until_loading" and a.status == "SUCCESS"]
        assert len(loaded) == 3 and "box_1" not in loaded
        assert result.outcome == "completed" and result.delivered == ("order_1",)


def test_call_help_answered_confirm_goes_on_with_the_humans_fix(tmp_path):
    scenario = scenario_file(
        tmp_path,
        "absent",
        "operators:\n  - {name: operator_warehouse_1, location: warehouse_1}\n"
        "  - {name: operator_workstation_1, location: workstation_1, patience: 5}\n"
        "  - {name: operator_workstation_2, location: workstation_2}\n"
        "faults:\n  - {at: 0.0, type: operator_absent, operator: operator_workstation_1}\n",
        base="scenario.yaml",
    )
    case = _case(scenario, "conf", responders=(_answer_every_help("confirm"),))
    with store_at(tmp_path) as store:
        result = run(case, store)
        decisions = [d.strategy for d in events(store, "conf", "RecoveryDecided")]
        assert decisions == ["RepeatLastAction", "CallHelp"]
        assert [a.action for a in events(store, "conf", "ActionFinished")][-1] == "dock"
        assert result.outcome == "completed" and result.delivered == ("order_1",)


def test_remove_failure_task_drops_the_order_and_serves_the_rest(tmp_path):
    rules = _rules_with(tmp_path, "Table2Rule2", "RemoveFailureTask")
    case = _case(
        "case_4_1",
        "rm",
        orders=(BOX_ORDER, CYLINDER_ORDER),
        inputs=(stock_report_missing("box_1", "warehouse_1", 0.1),),
    )
    with store_at(tmp_path) as store:
        result = run(case, store, rules=rules)
        (decision,) = events(store, "rm", "RecoveryDecided")
        assert (decision.strategy, decision.rule) == ("RemoveFailureTask", "Table2Rule2")
        assert decision.details["removed_order"] == "order_1"
        final = events(store, "rm", "PlanProduced")[-1].actions
        assert not any("box_1" in step for step in final)
        assert result.outcome == "completed" and result.delivered == ("order_2",)


def test_ignore_failure_skips_a_failed_dock(tmp_path):
    with store_at(tmp_path, "nominal") as store:
        run(_case("scenario", "nom"), store)
        dock_start = next(
            r.sim_time
            for r in store.read_stream("mission-nom")
            if r.event_type == "ActionStarted" and r.payload["action"] == "dock"
        )
    scenario = scenario_file(
        tmp_path,
        "dockout",
        f"faults:\n  - {{at: {dock_start + 1.0}, type: network_outage, robot: idmind, duration: 1000}}\n",
        base="scenario.yaml",
    )
    rules = _rules_with(tmp_path, "Table2Rule8", "IgnoreFailure")
    with store_at(tmp_path) as store:
        result = run(_case(scenario, "ign"), store, rules=rules)
        (failure,) = events(store, "ign", "FailureDetected")
        assert failure.task == ("dock", "idmind")
        (decision,) = events(store, "ign", "RecoveryDecided")
        assert (decision.strategy, decision.rule) == ("IgnoreFailure", "Table2Rule8")
        assert events(store, "ign", "PlanProduced")[-1].actions == ()
        assert result.outcome == "completed" and result.delivered == ("order_1",)


def test_planning_three_times_then_abort(tmp_path):
    sphere = MissionOrder("order_x", "workstation_1", "sphere", None, 1, "HighPriority", "TightSchedule")
    with store_at(tmp_path) as store:
        result = run(_case("scenario", "noplan", orders=(sphere,)), store)
        attempts = events(store, "noplan", "PlanNotFound", "PlannerCrashed", "PlanningTimedOut")
        assert len(attempts) == 3
        assert not events(store, "noplan", "PlanProduced")
        assert not events(store, "noplan", "GlobalRecoveryPerformed")
        (aborted,) = events(store, "noplan", "MissionAborted")
        assert aborted.reason == "no feasible plan"
        status = [r.event for r in store.read_stream("world") if r.event_type == "RobotStatusChanged"]
        assert status[-1].status == "NonCandidateForMission"
        assert result.outcome == "aborted"


def test_replanning_three_times_global_recovery_twice_then_abort(tmp_path):
    scenario = scenario_file(
        tmp_path,
        "stuck",
        "operators:\n  - {name: operator_warehouse_1, location: warehouse_1, patience: 5}\n"
        "  - {name: operator_workstation_1, location: workstation_1}\n"
        "faults:\n  - {at: 0.0, type: operator_absent, operator: operator_warehouse_1}\n",
        base="scenario.yaml",
    )
    case = _case(
        scenario, "stuck", responders=(_answer_every_help("retry"),), policy=PolicyConfigured(max_sim_time=3600)
    )
    with store_at(tmp_path) as store:
        result = run(case, store)
        failures = events(store, "stuck", "FailureDetected")
        assert {f.failure_kind for f in failures} == {"HumanRobotInteractionFailures"}
        # (1 + 3 replans) executions per contextual level, 1 + 2 global recoveries of it.
        assert len(failures) == 12
        assert len(events(store, "stuck", "RecoveryDecided")) == 9
        globals_ = events(store, "stuck", "GlobalRecoveryPerformed")
        assert [g.attempt for g in globals_] == [1, 2]
        assert events(store, "stuck", "MissionAborted")[0].reason == "contextual and global recoveries exhausted"
        assert events(store, "stuck", "HelpRequested")[-1].options == ("reboot",)
        assert result.outcome == "aborted"
