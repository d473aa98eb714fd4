"""The decision table of Tables 1 and 2, read from the ontology's rule individuals."""

from __future__ import annotations

import itertools
import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from orchestrator.cli import app
from orchestrator.errors import OntologyError
from orchestrator.knowledge.rules import RecoveryRules
from orchestrator.resources import data_path

# Bernardo et al., Table 1: (priority, time, resources) -> strategy.
TABLE_1 = {
    ("HighPriority", "TightSchedule", "ResourcesAvailable"): "ChangeForEquivalentTask",
    ("HighPriority", "TightSchedule", "ResourcesNotAvailable"): "CallHelp",
    ("HighPriority", "FlexibleSchedule", "ResourcesAvailable"): "RepeatLastAction",
    ("LowPriority", "TightSchedule", "ResourcesAvailable"): "RepeatLastAction",
    ("LowPriority", "TightSchedule", "ResourcesNotAvailable"): "CallHelp",
    ("LowPriority", "FlexibleSchedule", "ResourcesNotAvailable"): "IgnoreFailure",
}
# Table 2: narrative -> (rule number, strategy).
TABLE_2 = {
    "IncompleteDiagnosis": (1, "RepeatLastAction"),
    "EquivalentTaskExists": (2, "ChangeForEquivalentTask"),
    "RemovableTask": (3, "RemoveFailureTask"),
    "IrrelevantFailure": (4, "IgnoreFailure"),
    "AllStrategiesTried": (5, "CallHelp"),
    "LackOfResources": (6, "CallHelp"),
    "EnvironmentalConstraint": (7, "ChangeForEquivalentTask"),
    "TemporaryIssue": (8, "RepeatLastAction"),
    "CriticalSystemError": (9, "CallHelp"),
    "MechanicalErrorNarrative": (10, "CallHelp"),
    "SoftwareErrorNarrative": (11, "CallHelp"),
}
# amrorch's addition (issue 13): LowBattery's narrative recharges at the dock.
ADDED_TABLE_2 = {"BatteryDepleted": (12, "RechargeAtDock")}
CONTEXTS = list(
    itertools.product(
        ("HighPriority", "LowPriority"),
        ("TightSchedule", "FlexibleSchedule"),
        ("ResourcesAvailable", "ResourcesNotAvailable"),
    )
)
HIGH_TIGHT_OK = ("HighPriority", "TightSchedule", "ResourcesAvailable")


@pytest.fixture(scope="module")
def rules() -> RecoveryRules:
    return RecoveryRules.load()


@pytest.fixture
def ontology_copy(tmp_path: Path) -> Path:
    copy = tmp_path / "ontology"
    shutil.copytree(data_path("ontology"), copy)
    return copy


def _edit_rules(copy: Path, old: str, new: str) -> None:
    path = copy / "rules.ttl"
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new, 1))


def test_the_loaded_table_is_the_papers(rules):
    table1 = {(r.priority, r.time_constraint, r.resources): r.strategy for r in rules.rules if r.table == 1}
    table2 = {r.narrative: (r.number, r.strategy) for r in rules.rules if r.table == 2}
    assert table1 == TABLE_1
    assert table2 == {**TABLE_2, **ADDED_TABLE_2}
    assert [r.rule_id for r in rules.rules][:2] == ["Table1Rule1", "Table1Rule2"]
    assert [(r.table, r.number) for r in rules.rules] == sorted((r.table, r.number) for r in rules.rules)


@pytest.mark.parametrize("narrative", sorted(TABLE_2))
def test_every_table_2_rule_gives_the_papers_strategy_in_every_context(rules, narrative):
    number, strategy = TABLE_2[narrative]
    for context in CONTEXTS:
        decision = rules.select(narrative, *context, tried=frozenset())
        assert (decision.strategy, decision.rule_id, decision.table) == (strategy, f"Table2Rule{number}", 2)


@pytest.mark.parametrize("context", sorted(TABLE_1))
def test_every_table_1_rule_refines_once_the_narrative_strategy_was_tried(rules, context):
    # TemporaryIssue -> RepeatLastAction (Table 2, rule 8); once tried, the context decides.
    decision = rules.select("TemporaryIssue", *context, tried=frozenset({"RepeatLastAction"}))
    expected = TABLE_1[context]
    if expected == "RepeatLastAction":  # the context's strategy was tried too: last resort
        assert (decision.strategy, decision.rule_id) == ("CallHelp", "Table2Rule5")
    else:
        assert decision.table == 1
        assert decision.strategy == expected
        assert decision.rule_id.startswith("Table1Rule")
        assert rules.table1(*context).rule_id == decision.rule_id


def test_a_tried_strategy_is_not_chosen_again(rules):
    decision = rules.select("EquivalentTaskExists", *HIGH_TIGHT_OK, tried=frozenset({"ChangeForEquivalentTask"}))
    assert (decision.strategy, decision.rule_id) == ("CallHelp", "Table2Rule5")
    decision = rules.select(
        "IncompleteDiagnosis",
        "HighPriority",
        "FlexibleSchedule",
        "ResourcesAvailable",
        tried=frozenset({"RepeatLastAction"}),
    )
    assert (decision.strategy, decision.rule_id) == ("CallHelp", "Table2Rule5")
    assert "RepeatLastAction" in decision.reason


@pytest.mark.parametrize(
    "context",
    [
        ("HighPriority", "FlexibleSchedule", "ResourcesNotAvailable"),
        ("LowPriority", "FlexibleSchedule", "ResourcesAvailable"),
    ],
)
def test_the_two_contexts_table_1_leaves_out_fall_through_to_table_2_then_call_help(rules, context):
    assert rules.table1(*context) is None
    first = rules.select("TemporaryIssue", *context, tried=frozenset())
    assert (first.strategy, first.rule_id) == ("RepeatLastAction", "Table2Rule8")
    then = rules.select("TemporaryIssue", *context, tried=frozenset({"RepeatLastAction"}))
    assert (then.strategy, then.rule_id) == ("CallHelp", "Table2Rule5")


def test_call_help_is_the_last_resort_even_when_tried(rules):
    decision = rules.select("LackOfResources", *HIGH_TIGHT_OK, tried=frozenset({"CallHelp"}))
    assert decision.strategy == "ChangeForEquivalentTask"  # the context offers another strategy first
    decision = rules.select("LackOfResources", *HIGH_TIGHT_OK, tried=frozenset({"CallHelp", "ChangeForEquivalentTask"}))
    assert (decision.strategy, decision.rule_id) == ("CallHelp", "Table2Rule5")


def test_decisions_are_deterministic(rules):
    again = RecoveryRules.load()
    for narrative, context in itertools.product(sorted(TABLE_2), CONTEXTS):
        for tried in (frozenset(), frozenset({TABLE_2[narrative][1]}), frozenset({"RepeatLastAction", "CallHelp"})):
            assert rules.select(narrative, *context, tried) == again.select(narrative, *context, tried)


def test_changing_a_rule_in_the_ontology_file_changes_the_decision(ontology_copy):
    before = RecoveryRules.load([ontology_copy]).select("EquivalentTaskExists", *HIGH_TIGHT_OK)
    _edit_rules(
        ontology_copy,
        "amr:forNarrative amr:EquivalentTaskExists ;\n    amr:recommendsStrategy amr:ChangeForEquivalentTask .",
        "amr:forNarrative amr:EquivalentTaskExists ;\n    amr:recommendsStrategy amr:RemoveFailureTask .",
    )
    after = RecoveryRules.load([ontology_copy]).select("EquivalentTaskExists", *HIGH_TIGHT_OK)
    assert before.strategy == "ChangeForEquivalentTask"
    assert (after.strategy, after.rule_id) == ("RemoveFailureTask", "Table2Rule2")


def test_a_narrative_with_several_rules_lets_table_1_choose(ontology_copy):
    (ontology_copy / "more-rules.ttl").write_text(
        "@prefix amr: <https://w3id.org/amrorch/ontology#> .\n"
        "amr:Table2Rule13 a amr:RecoveryRule ; amr:ruleTable 2 ; amr:ruleNumber 13 ;\n"
        "    amr:forNarrative amr:EnvironmentalConstraint ; amr:recommendsStrategy amr:RepeatLastAction .\n"
    )
    rules = RecoveryRules.load([ontology_copy])
    by_context = rules.select("EnvironmentalConstraint", "HighPriority", "FlexibleSchedule", "ResourcesAvailable")
    assert (by_context.strategy, by_context.rule_id, by_context.table) == ("RepeatLastAction", "Table1Rule3", 1)
    not_admitted = rules.select("EnvironmentalConstraint", "HighPriority", "TightSchedule", "ResourcesNotAvailable")
    assert (not_admitted.strategy, not_admitted.rule_id) == ("ChangeForEquivalentTask", "Table2Rule7")


def test_a_rule_naming_an_unknown_strategy_is_an_error_naming_the_rule(ontology_copy):
    _edit_rules(ontology_copy, "amr:recommendsStrategy amr:IgnoreFailure .", "amr:recommendsStrategy amr:Pray .")
    with pytest.raises(
        OntologyError, match=r"rules.ttl:55: rule Table1Rule6: Pray is not an amr:RecoveryStrategy"
    ) as info:
        RecoveryRules.load([ontology_copy])
    assert "amr:Pray is declared in none of the files loaded (amrorch.ttl," in str(info.value)


def test_a_strategy_mistyped_in_another_file_is_blamed_where_it_is_declared(ontology_copy):
    # The rule is right; the strategy's own declaration (another file) has the wrong class.
    (ontology_copy / "strategies.ttl").write_text(
        "@prefix amr: <https://w3id.org/amrorch/ontology#> .\n"
        "@prefix owl: <http://www.w3.org/2002/07/owl#> .\n"
        "\n"
        "amr:Pray a owl:NamedIndividual, amr:RecoverStrategy .\n"
    )
    _edit_rules(ontology_copy, "amr:recommendsStrategy amr:IgnoreFailure .", "amr:recommendsStrategy amr:Pray .")
    with pytest.raises(OntologyError) as info:
        RecoveryRules.load([ontology_copy])
    message = str(info.value)
    assert message.startswith(f"{ontology_copy / 'rules.ttl'}:55: rule Table1Rule6: Pray is not")
    assert (
        f"amr:Pray is declared at {ontology_copy / 'strategies.ttl'}:4 as NamedIndividual, RecoverStrategy" in message
    )


def test_rules_loaded_without_the_file_declaring_strategies_say_so(ontology_copy):
    with pytest.raises(OntologyError) as info:
        RecoveryRules.load([ontology_copy / "rules.ttl", ontology_copy / "failrecont.ttl"])
    assert "is declared in none of the files loaded (rules.ttl, failrecont.ttl)" in str(info.value)


def test_a_rule_file_with_a_syntax_error_names_its_line(ontology_copy):
    _edit_rules(ontology_copy, "amr:ruleTable 1 ; amr:ruleNumber 6 ;", "amr:ruleTable 1 ; amr:ruleNumber 6 ;;; ]")
    with pytest.raises(OntologyError, match=r"rules.ttl:53: Turtle syntax error"):
        RecoveryRules.load([ontology_copy])


def test_two_rules_with_the_same_number_are_an_error(ontology_copy):
    _edit_rules(ontology_copy, "amr:ruleTable 2 ; amr:ruleNumber 11 ;", "amr:ruleTable 2 ; amr:ruleNumber 10 ;")
    with pytest.raises(
        OntologyError,
        match=r"rules.ttl:121: rules Table2Rule10 and Table2Rule11 are both Table 2, rule 10 \(Table2Rule10 at .*rules.ttl:113\)",
    ):
        RecoveryRules.load([ontology_copy])


def test_a_table_1_condition_outside_its_status_class_is_an_error(ontology_copy):
    _edit_rules(ontology_copy, "amr:whenTaskPriority amr:HighPriority", "amr:whenTaskPriority amr:TightSchedule")
    with pytest.raises(
        OntologyError, match=r"rules.ttl:24: rule Table1Rule1: TightSchedule is not a subclass of amr:Priority"
    ):
        RecoveryRules.load([ontology_copy])


def test_unknown_inputs_to_select_are_errors(rules):
    with pytest.raises(OntologyError, match="unknown narrative 'Bad luck'"):
        rules.select("Bad luck", *HIGH_TIGHT_OK)
    with pytest.raises(OntologyError, match="unknown priority 'Urgent'"):
        rules.select("TemporaryIssue", "Urgent", "TightSchedule", "ResourcesAvailable")
    with pytest.raises(OntologyError, match="unknown strategies in tried: Pray"):
        rules.select("TemporaryIssue", *HIGH_TIGHT_OK, tried=frozenset({"Pray"}))


def test_cli_rules_prints_the_table_from_the_ontology():
    result = CliRunner().invoke(app, ["ontology", "rules"])
    assert result.exit_code == 0, result.output
    lines = result.output.splitlines()
    assert len(lines) == 18
    assert lines[0].startswith("Table1Rule1") and lines[0].endswith("-> ChangeForEquivalentTask")
    assert lines[-2].startswith("Table2Rule11") and lines[-2].endswith("-> CallHelp")
    assert lines[-1].startswith("Table2Rule12") and lines[-1].endswith("-> RechargeAtDock")
