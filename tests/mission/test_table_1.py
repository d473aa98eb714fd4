"""Every row of Table 1 reached from a scenario, its context computed from the order's data.

Table 1 decides when the narrative's own strategy was tried for the same task and failure
(`RecoveryRules.select`, step 4). Two network outages on the first move (TemporaryIssue:
RepeatLastAction first) reach the rows whose strategy is not RepeatLastAction; a crashed
navigation software (SoftwareError: CallHelp first, a human answers "retry") the two rows
that repeat. Priority comes from the order's class and the schedule from its deadline
against the plan's estimated completion; the labels the client states say the opposite,
and lose. Resources come from Listings 1-2: six boxes are more than any place can spare.
"""

from __future__ import annotations

import pytest

from orchestrator.events import OperatorResponded
from orchestrator.mission.state import MissionOrder
from orchestrator.runtime.cases import CaseStudy
from orchestrator.runtime.scripts import ScheduledInput
from tests.mission.helpers import events, run, scenario_file, store_at
from tests.mission.test_defects import assert_replays

TWO_OUTAGES = (
    "faults:\n  - {at: 4.0, type: network_outage, robot: idmind, duration: 1.0}\n"
    "  - {at: 8.0, type: network_outage, robot: idmind, duration: 1.0}\n"
)
CRASH = "faults:\n  - {at: 4.0, type: software_crash, robot: idmind}\n"
NEAR, FAR = 100.0, 5000.0  # deadlines: the plan needs about 200 s


def _order(order_class: str, deadline: float, quantity: int) -> MissionOrder:
    high = order_class == "urgent"
    tight = deadline == NEAR
    return MissionOrder(
        "order_1",
        "workstation_1",
        "box",
        "box_1",
        quantity,
        priority="LowPriority" if high else "HighPriority",  # the stated labels are wrong on purpose
        time_constraint="FlexibleSchedule" if tight else "TightSchedule",
        order_class=order_class,
        deadline=deadline,
    )


def _answer_every_help(action: str):
    def respond(event, now):
        if type(event).__name__ == "HelpRequested" and "reboot" not in event.options:
            return [ScheduledInput(now + 1.0, "world", OperatorResponded(event.request_id, action, "tester"))]
        return []

    return respond


@pytest.mark.parametrize(
    "rule, order_class, deadline, quantity, faults, strategy",
    [
        ("Table1Rule1", "urgent", NEAR, 1, TWO_OUTAGES, "ChangeForEquivalentTask"),
        ("Table1Rule2", "urgent", NEAR, 6, TWO_OUTAGES, "CallHelp"),
        ("Table1Rule3", "urgent", FAR, 1, CRASH, "RepeatLastAction"),
        ("Table1Rule4", "standard", NEAR, 1, CRASH, "RepeatLastAction"),
        ("Table1Rule5", "standard", NEAR, 6, TWO_OUTAGES, "CallHelp"),
        ("Table1Rule6", "standard", FAR, 6, TWO_OUTAGES, "IgnoreFailure"),
    ],
)
def test_every_table_1_row_is_reached_from_a_scenario(
    tmp_path, rule, order_class, deadline, quantity, faults, strategy
):
    scenario = scenario_file(tmp_path, "t1", faults, base="scenario.yaml")
    case = CaseStudy(
        name=rule,
        scenario=scenario,
        mission_id="t1",
        robot="idmind",
        orders=(_order(order_class, deadline, quantity),),
        # A human retries after the crash (its first strategy is CallHelp), and aborts a CallHelp of Table 1.
        responders=(_answer_every_help("retry" if faults == CRASH else "abort"),),
    )
    with store_at(tmp_path) as store:
        run(case, store)
        first, second = events(store, "t1", "FailureDetected")[:2]
        assert first.task == second.task
        diagnosis = events(store, "t1", "FailureDiagnosed")[1]
        priority, schedule = (
            ("HighPriority" if order_class == "urgent" else "LowPriority"),
            ("TightSchedule" if deadline == NEAR else "FlexibleSchedule"),
        )
        resources = "ResourcesAvailable" if quantity == 1 else "ResourcesNotAvailable"
        assert (diagnosis.priority, diagnosis.time_constraint, diagnosis.resources) == (priority, schedule, resources)
        decision = events(store, "t1", "RecoveryDecided")[1]
        assert (decision.rule, decision.strategy) == (rule, strategy)
        context = decision.details["context"]
        assert context["priority_from"] == f"class {order_class}" and context["deadline"] == deadline
        assert (context["slack"] < context["margin"]) == (deadline == NEAR)
        assert_replays(store)
