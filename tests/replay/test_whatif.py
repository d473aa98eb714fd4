"""What-if replay under another policy, and the replay of a mission that ran out of retries."""

from __future__ import annotations

import pytest

from orchestrator.errors import ConfigurationError
from orchestrator.events import OperatorResponded, PolicyConfigured
from orchestrator.replay import load_policy_file, verify, what_if
from orchestrator.runtime.cases import BOX_ORDER, CaseStudy, case_4_1, run_case
from orchestrator.runtime.scripts import ScheduledInput
from tests.mission.helpers import events, scenario_file, store_at


def _answer_every_help(action: str, after: float = 1.0):
    def respond(event, now):
        if type(event).__name__ == "HelpRequested" and "reboot" not in event.options:
            return [ScheduledInput(now + after, "world", OperatorResponded(event.request_id, action, "tester"))]
        return []

    return respond


@pytest.fixture(scope="module")
def stuck(tmp_path_factory):
    """The retries mission of tests/mission/test_strategies.py: 3 replans, 2 global recoveries, abort."""
    tmp = tmp_path_factory.mktemp("stuck")
    scenario = scenario_file(
        tmp,
        "stuck",
        "operators:\n  - {name: operator_warehouse_1, location: warehouse_1, patience: 5}\n"
        "  - {name: operator_workstation_1, location: workstation_1}\n"
        "faults:\n  - {at: 0.0, type: operator_absent, operator: operator_warehouse_1}\n",
        base="scenario.yaml",
    )
    case = CaseStudy(
        name="stuck",
        scenario=scenario,
        mission_id="stuck",
        robot="idmind",
        orders=(BOX_ORDER,),
        responders=(_answer_every_help("retry"),),
        policy=PolicyConfigured(max_sim_time=3600),
    )
    store = store_at(tmp)
    result = run_case(case, store)
    yield store, result
    store.close()


@pytest.mark.slow
def test_a_mission_that_ran_out_of_retries_replays_identically(stuck):
    store, _ = stuck
    (report,) = verify(store, "stuck")
    assert report.identical, report.divergence.describe()
    assert len(events(store, "stuck", "GlobalRecoveryPerformed")) == 2  # folded from the world's reports


@pytest.mark.slow
def test_no_global_recovery_aborts_the_retries_mission_earlier(stuck):
    store, recorded = stuck
    policy = PolicyConfigured(name="no-global", global_recovery_attempts=0)
    report = what_if(store, "stuck", policy)
    # The histories agree through the first contextual level, then part where the
    # recorded mission began its first global recovery and the alternative gave up.
    first_global = next(
        r.position for r in store.read_stream("mission-stuck") if r.event_type == "GlobalRecoveryPerformed"
    )
    assert report.parted_at is not None and report.parted_at < first_global
    assert report.recorded_outcome == "aborted" and report.outcome == "aborted"
    assert report.sim_time < recorded.sim_time / 2
    # The alternative's abort (its CallHelp, NonCandidateForMission and MissionAborted) is where they part.
    assert report.alternative_event in ("HelpRequested", "RobotStatusChanged", "MissionAborted")
    assert f"part at position {report.parted_at}" in report.describe()


def test_the_same_policy_gives_the_same_history(tmp_path):
    with store_at(tmp_path) as store:
        run_case(case_4_1("same"), store)
        policy = next(r.event for r in store.read_stream("mission-same") if r.event_type == "PolicyConfigured")
        report = what_if(store, "same", policy)
    assert (report.parted_at, report.recorded_event, report.alternative_event) == (None, None, None)
    assert report.outcome == "completed" and report.delivered == ("order_1",)
    assert "do not part" in report.describe()


def test_what_if_refuses_a_position_outside_the_mission(tmp_path):
    with store_at(tmp_path) as store:
        run_case(case_4_1("m"), store)
        with pytest.raises(ConfigurationError, match="position 1 is not an event of mission 'm'"):
            what_if(store, "m", PolicyConfigured(), 1)


def test_policy_file_overrides_only_the_fields_it_sets(tmp_path):
    path = tmp_path / "p.toml"
    path.write_text("replanning_attempts = 1\ntick_period = 1\n")
    policy = load_policy_file(path, PolicyConfigured(planning_attempts=5))
    assert (policy.planning_attempts, policy.replanning_attempts, policy.tick_period) == (5, 1, 1.0)
    assert policy.name == "what-if:p"


def test_a_policy_file_sets_the_context_fields_of_table_1(tmp_path):
    path = tmp_path / "ctx.toml"
    path.write_text('high_priority_classes = ["urgent", "line_stop"]\ndeadline_margin = 30\nbattery_reserve = 0.1\n')
    policy = load_policy_file(path, PolicyConfigured())
    assert policy.high_priority_classes == ("urgent", "line_stop")
    assert (policy.deadline_margin, policy.battery_reserve) == (30.0, 0.1)


@pytest.mark.parametrize(
    "body, message",
    [
        ("retries = 1\n", "unknown field 'retries'"),
        ('replanning_attempts = "two"\n', "field 'replanning_attempts' must be int"),
        ("replanning_attempts = true\n", "field 'replanning_attempts' must be int"),
        ("replanning_attempts = -1\n", "must be >= 0"),
        ("tick_period = 0\n", "'tick_period' must be > 0"),
        ("replanning_attempts = \n", "not valid TOML"),
        ("high_priority_classes = [1]\n", "'high_priority_classes' must be a list of strings"),
    ],
)
def test_bad_policy_files_name_the_file_and_the_field(tmp_path, body, message):
    path = tmp_path / "bad.toml"
    path.write_text(body)
    with pytest.raises(ConfigurationError, match=message) as info:
        load_policy_file(path, PolicyConfigured())
    assert str(path) in str(info.value)
