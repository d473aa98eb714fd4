"""HermiT (Java, through owlready2) over the shipped ontology and deliberately broken copies."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from orchestrator.cli import app
from orchestrator.knowledge.ontology import ConsistencyReport, check_consistency
from orchestrator.resources import data_path

pytestmark = pytest.mark.slow

PREFIXES = (
    "@prefix amr: <https://w3id.org/amrorch/ontology#> .\n"
    "@prefix on: <http://www.semanticweb.org/idmind#> .\n"
    "@prefix owl: <http://www.w3.org/2002/07/owl#> .\n"
    "@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .\n"
)


def _copy_with(tmp_path: Path, extra: str) -> Path:
    copy = tmp_path / "ontology"
    shutil.copytree(data_path("ontology"), copy)
    (copy / "zz-broken.ttl").write_text(PREFIXES + extra)
    return copy


@pytest.fixture(scope="module")
def shipped() -> ConsistencyReport:
    return check_consistency()


def test_the_shipped_ontology_is_consistent_without_unsatisfiable_classes(shipped):
    assert shipped.consistent
    assert shipped.unsatisfiable == ()
    assert shipped.ok
    assert len(shipped.files) == len(list(data_path("ontology").glob("*.ttl")))


def test_the_ontology_with_the_lab_world_is_consistent():
    result = CliRunner().invoke(app, ["ontology", "check", "--world"])
    assert result.exit_code == 0, result.output
    assert f"files: {len(list(data_path('ontology').glob('*.ttl'))) + 1}" in result.output


def test_a_class_under_two_disjoint_classes_is_reported_unsatisfiable(tmp_path):
    copy = _copy_with(tmp_path, "amr:UrgentButNot a owl:Class ; rdfs:subClassOf amr:HighPriority, amr:LowPriority .\n")
    report = check_consistency([copy])
    assert report.consistent
    assert report.unsatisfiable == ("amr:UrgentButNot",)
    assert not report.ok


def test_an_individual_in_disjoint_classes_makes_it_inconsistent_and_is_named(tmp_path):
    copy = _copy_with(tmp_path, "amr:order7 a owl:NamedIndividual, amr:TightSchedule, amr:FlexibleSchedule .\n")
    report = check_consistency([copy])
    assert not report.consistent
    assert any(
        "amr:order7" in line and "amr:FlexibleSchedule" in line and "amr:TightSchedule" in line
        for line in report.inconsistent_explanation
    ), report.inconsistent_explanation


def test_a_range_violation_names_the_individual_and_its_class(tmp_path):
    # on:hasLocation ranges over on:location, which is disjoint from on:component.
    copy = _copy_with(tmp_path, "on:box_9 a on:box ; on:hasLocation on:box_10 .\non:box_10 a on:box .\n")
    report = check_consistency([copy])
    assert not report.consistent
    assert any("on:box_10" in line and "on:box" in line for line in report.inconsistent_explanation)


def test_cli_check_exits_0_for_the_shipped_ontology():
    result = CliRunner().invoke(app, ["ontology", "check"])
    assert result.exit_code == 0, result.output
    assert "consistent: yes" in result.output
    assert "unsatisfiable classes: none" in result.output


def test_cli_check_exits_1_naming_the_offending_classes(tmp_path):
    copy = _copy_with(
        tmp_path,
        "amr:UrgentButNot a owl:Class ; rdfs:subClassOf amr:HighPriority, amr:LowPriority .\n"
        "amr:task3 a amr:UrgentButNot .\n",
    )
    result = CliRunner().invoke(app, ["ontology", "check", "--file", str(copy)])
    assert result.exit_code == 1
    assert "consistent: NO" in result.output
    assert "amr:UrgentButNot" in result.output
    assert "amr:task3" in result.output


def test_cli_check_reports_a_parse_error_in_one_line_with_file_and_line(tmp_path):
    bad = tmp_path / "bad.ttl"
    bad.write_text(PREFIXES + 'amr:A a owl:Class ;\n  rdfs:label "unterminated .\n')
    result = CliRunner().invoke(app, ["ontology", "check", "--file", str(bad)])
    assert result.exit_code == 1
    assert f"{bad}:6:" in result.output
    assert len(result.output.strip().splitlines()) == 1


def test_a_rule_with_two_strategies_breaks_the_functional_property_and_is_named(tmp_path):
    copy = _copy_with(tmp_path, "amr:Table2Rule8 amr:recommendsStrategy amr:CallHelp .\n")
    report = check_consistency([copy])
    assert not report.consistent
    assert any(
        line.startswith("amr:Table2Rule8 cannot be an instance of amr:RecoveryRule")
        for line in report.inconsistent_explanation
    ), report.inconsistent_explanation
