"""`amrorch ontology ...`: check the ontology with HermiT, print the rule table and taxonomy.

A thin shell over `ontology.py`, `reasoning.py` and `rules.py`; project errors
(a file that does not parse, a malformed rule) become one-line messages through
the CLI's error-translating group.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from orchestrator.knowledge.ontology import check_consistency, default_narrative, failure_kinds, failure_taxonomy
from orchestrator.knowledge.rules import RecoveryRules
from orchestrator.resources import data_path

ontology_app = typer.Typer(
    help="The domain ontology: HermiT check, recovery rules, failure taxonomy.", no_args_is_help=True
)

FilesOption = Annotated[
    list[Path] | None,
    typer.Option("--file", "-f", help="Ontology file or folder (repeatable); default: the shipped ontology/."),
]


@ontology_app.command("check")
def check(
    file: FilesOption = None,
    world: Annotated[bool, typer.Option("--world", help="Also check the lab world's individuals.")] = False,
) -> None:
    """Run HermiT: print consistency and unsatisfiable classes; exit 1 unless both are clean."""
    paths: list[Path] = list(file or [data_path("ontology")])
    if world:
        paths.append(data_path("domains", "lab", "world.ttl"))
    report = check_consistency(paths)
    for line in report.lines():
        typer.echo(line)
    if not report.ok:
        raise typer.Exit(1)


@ontology_app.command("rules")
def rules(file: FilesOption = None) -> None:
    """Print the decision table read from the rule individuals (Tables 1 and 2)."""
    table = RecoveryRules.load(file or None)
    for rule in table.rules:
        if rule.table == 1:
            when = f"{rule.priority} {rule.time_constraint} {rule.resources}"
        else:
            when = f"{rule.narrative}"
        typer.echo(f"{rule.rule_id:<12} table {rule.table}  {when:<58} -> {rule.strategy}")


@ontology_app.command("taxonomy")
def taxonomy(file: FilesOption = None) -> None:
    """Print every failure kind with its ancestors and default narrative."""
    for kind in failure_kinds(file or None):
        chain = " < ".join(failure_taxonomy(kind, file or None))
        typer.echo(f"{chain}  [{default_narrative(kind, file or None)}]")
