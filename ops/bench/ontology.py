"""Figures for the ontology: parse, HermiT check, rule-table load, and per-decision cost.

The peer for a decision is answering the same Table 2 lookup with an rdflib SPARQL
query over the ontology graph at decision time, which is what the decision table
read once at start-up replaces. Prints `name: value unit` lines; not a test.
"""

from __future__ import annotations

import itertools
import time

from rdflib import URIRef
from rdflib.plugins.sparql import prepareQuery

from orchestrator.knowledge.namespaces import AMR, sparql_prefixes
from orchestrator.knowledge.ontology import check_consistency, ontology_files, parse_file, read_graph
from orchestrator.knowledge.rules import RecoveryRules

NARRATIVES = (
    "IncompleteDiagnosis",
    "EquivalentTaskExists",
    "RemovableTask",
    "IrrelevantFailure",
    "AllStrategiesTried",
    "LackOfResources",
    "EnvironmentalConstraint",
    "TemporaryIssue",
    "CriticalSystemError",
    "MechanicalErrorNarrative",
    "SoftwareErrorNarrative",
)
CONTEXTS = tuple(
    itertools.product(
        ("HighPriority", "LowPriority"),
        ("TightSchedule", "FlexibleSchedule"),
        ("ResourcesAvailable", "ResourcesNotAvailable"),
    )
)
QUERY = (
    sparql_prefixes()
    + """
SELECT ?strategy ?number WHERE {
  ?rule a amr:RecoveryRule ; amr:ruleTable 2 ; amr:ruleNumber ?number ;
        amr:forNarrative ?narrative ; amr:recommendsStrategy ?strategy .
} ORDER BY ?number"""
)


def _timed(fn, repeat: int = 1) -> float:
    start = time.perf_counter()
    for _ in range(repeat):
        fn()
    return (time.perf_counter() - start) / repeat


def main() -> None:
    # --quick: the same figures (they take seconds); accepted so that every bench script has it.
    files = ontology_files()
    print(f"ontology_parse_all_files: {_timed(lambda: [parse_file(p) for p in files], 5) * 1e3:.1f} ms")
    print(f"hermit_consistency_check: {_timed(check_consistency):.2f} s")
    print(f"rule_table_load_from_cached_graph: {_timed(RecoveryRules.load, 5) * 1e3:.1f} ms")

    rules = RecoveryRules.load()
    cases = [(n, c) for n in NARRATIVES for c in CONTEXTS]
    table_s = _timed(lambda: [rules.select(n, *c) for n, c in cases], 50) / len(cases)
    print(f"decision_table_select: {table_s * 1e6:.1f} us/decision")

    graph = read_graph()
    prepared = prepareQuery(QUERY)  # parsed once, so the peer pays only evaluation

    def sparql_decision(narrative: str) -> str:
        rows = graph.query(prepared, initBindings={"narrative": URIRef(AMR + narrative)})
        return str(next(iter(rows))[0])

    sparql_s = _timed(lambda: [sparql_decision(n) for n, _ in cases[:: len(CONTEXTS)]], 3) / len(NARRATIVES)
    print(f"rdflib_sparql_per_decision: {sparql_s * 1e6:.1f} us/decision")
    print(f"decision_table_speedup_over_sparql: {sparql_s / table_s:.0f} x")


if __name__ == "__main__":
    main()
