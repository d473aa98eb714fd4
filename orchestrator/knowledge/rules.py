"""The recovery rules of Tables 1 and 2, read from the ontology into a decision table.

The rules are `amr:RecoveryRule` individuals in `ontology/rules.ttl`, not Python
literals: editing them there changes `RecoveryRules.select` with no code change.
This module decides a strategy from a diagnosis; it does not diagnose, and it does
not run the strategy.
"""

from __future__ import annotations

from dataclasses import dataclass

import rdflib
from rdflib.namespace import RDF, RDFS

from orchestrator.errors import OntologyError
from orchestrator.knowledge.namespaces import AMR, FRO
from orchestrator.knowledge.ontology import PathsArg, ontology_files, read_graph
from orchestrator.knowledge.source_lines import StatementIndex

ALL_STRATEGIES_TRIED = "AllStrategiesTried"
_A = rdflib.Namespace(AMR)
_CONTEXT = (
    ("priority", _A.whenTaskPriority, _A.Priority),
    ("time_constraint", _A.whenTimeConstraint, _A.TimeConstraint),
    ("resources", _A.whenResourceAvailability, _A.ResourcesAvailability),
)


@dataclass(frozen=True, slots=True)
class RecoveryRule:
    """One row of Table 1 (context conditions) or Table 2 (a narrative condition)."""

    rule_id: str
    table: int
    number: int
    strategy: str
    narrative: str | None = None
    priority: str | None = None
    time_constraint: str | None = None
    resources: str | None = None


@dataclass(frozen=True, slots=True)
class RuleDecision:
    """The strategy chosen, the rule that fired, its table (1 or 2) and why."""

    strategy: str
    rule_id: str
    table: int
    reason: str


def _local(node: rdflib.term.Node) -> str:
    return str(node).rsplit("#", 1)[-1]


class RuleProblem(OntologyError):
    """What is wrong with one rule, and the statement at fault (located in the files by `load`)."""

    def __init__(
        self,
        message: str,
        rule: rdflib.term.Node,
        prop: rdflib.term.Node | None = None,
        value: rdflib.term.Node | None = None,
    ) -> None:
        super().__init__(message)
        self.rule, self.prop, self.value = rule, prop, value


def _one(graph: rdflib.Graph, rule: rdflib.URIRef, prop: rdflib.URIRef) -> rdflib.term.Node | None:
    values = sorted(graph.objects(rule, prop))
    if len(values) > 1:
        raise RuleProblem(
            f"rule {_local(rule)}: {len(values)} values for amr:{_local(prop)} "
            f"({', '.join(_local(v) for v in values)}); expected one",
            rule,
            prop,
            values[-1],
        )
    return values[0] if values else None


def _require(graph: rdflib.Graph, rule: rdflib.URIRef, prop: rdflib.URIRef) -> rdflib.term.Node:
    value = _one(graph, rule, prop)
    if value is None:
        raise RuleProblem(f"rule {_local(rule)}: missing amr:{_local(prop)}", rule)
    return value


def _located(problem: RuleProblem, paths: PathsArg, graph: rdflib.Graph) -> OntologyError:
    """`problem` with the file and line of the statement at fault, and where the thing it names is declared."""
    index = StatementIndex(ontology_files(paths))
    where = (
        index.first(problem.rule, problem.prop, problem.value)
        or index.first(problem.rule, problem.prop)
        or index.first(problem.rule, RDF.type, _A.RecoveryRule)
        or "ontology"
    )
    message = f"{where}: {problem}"
    if problem.value is not None and isinstance(problem.value, rdflib.URIRef) and problem.prop != RDF.type:
        declared = index.where(problem.value, RDF.type)
        types = sorted(_local(t) for t in graph.objects(problem.value, RDF.type))
        if declared:
            path, line = declared[0]
            message += f"; amr:{_local(problem.value)} is declared at {path}:{line} as {', '.join(types)}"
        else:
            loaded = ", ".join(p.name for p in ontology_files(paths))
            message += f"; amr:{_local(problem.value)} is declared in none of the files loaded ({loaded})"
    return OntologyError(message)


def _subclasses(graph: rdflib.Graph, parent: rdflib.URIRef) -> set[rdflib.term.Node]:
    return set(graph.transitive_subjects(RDFS.subClassOf, parent)) - {parent}


def _where_rule(node: rdflib.term.Node, paths: PathsArg) -> str:
    return StatementIndex(ontology_files(paths)).first(node, RDF.type, _A.RecoveryRule) or "ontology"


class RecoveryRules:
    """The decision table of Tables 1 and 2, built from the ontology's rule individuals."""

    def __init__(
        self,
        rules: tuple[RecoveryRule, ...],
        narratives: frozenset[str],
        strategies: frozenset[str],
        context_values: dict[str, frozenset[str]],
    ):
        self.rules = tuple(sorted(rules, key=lambda r: (r.table, r.number)))
        self.narratives = narratives
        self.strategies = strategies
        self.context_values = context_values
        if not any(r.table == 2 and r.narrative == ALL_STRATEGIES_TRIED for r in self.rules):
            raise OntologyError(f"no Table 2 rule for amr:{ALL_STRATEGIES_TRIED}: the last resort is missing")

    @classmethod
    def load(cls, paths: PathsArg = None) -> RecoveryRules:
        """Read every amr:RecoveryRule from the ontology files (default: the shipped ones)."""
        graph = read_graph(paths)
        narratives = {s for s in graph.subjects(RDF.type, rdflib.URIRef(FRO + "FailureNarrative"))}
        strategies = {s for s in graph.subjects(RDF.type, _A.RecoveryStrategy)}
        rules: list[RecoveryRule] = []
        seen: dict[tuple[int, int], str] = {}
        nodes: dict[str, rdflib.term.Node] = {}
        for node in sorted(graph.subjects(RDF.type, _A.RecoveryRule)):
            try:
                rule = cls._read_rule(graph, node, narratives, strategies)
                if (rule.table, rule.number) in seen:
                    first = seen[(rule.table, rule.number)]
                    raise RuleProblem(
                        f"rules {first} and {rule.rule_id} are both Table {rule.table}, rule {rule.number} "
                        f"({first} at {_where_rule(nodes[first], paths)})",
                        node,
                        _A.ruleNumber,
                    )
            except RuleProblem as problem:
                raise _located(problem, paths, graph) from None
            seen[(rule.table, rule.number)] = rule.rule_id
            nodes[rule.rule_id] = node
            rules.append(rule)
        contexts: dict[tuple, str] = {}
        for rule in rules:
            if rule.table == 1:
                key = (rule.priority, rule.time_constraint, rule.resources)
                if key in contexts:
                    problem = RuleProblem(
                        f"rules {contexts[key]} and {rule.rule_id} have the same Table 1 context "
                        f"({contexts[key]} at {_where_rule(nodes[contexts[key]], paths)})",
                        nodes[rule.rule_id],
                    )
                    raise _located(problem, paths, graph)
                contexts[key] = rule.rule_id
        return cls(
            tuple(rules),
            frozenset(_local(n) for n in narratives),
            frozenset(_local(s) for s in strategies),
            {
                field: frozenset(_local(c) for c in _subclasses(graph, parent) if isinstance(c, rdflib.URIRef))
                for field, _, parent in _CONTEXT
            },
        )

    @staticmethod
    def _read_rule(
        graph: rdflib.Graph,
        node: rdflib.term.Node,
        narratives: set[rdflib.term.Node],
        strategies: set[rdflib.term.Node],
    ) -> RecoveryRule:
        rule_id = _local(node)
        table = _require(graph, node, _A.ruleTable)
        number = _require(graph, node, _A.ruleNumber)
        if not (isinstance(table, rdflib.Literal) and table.toPython() in (1, 2)):
            raise RuleProblem(f"rule {rule_id}: amr:ruleTable is {table!s}; expected 1 or 2", node, _A.ruleTable)
        if not (isinstance(number, rdflib.Literal) and isinstance(number.toPython(), int)):
            raise RuleProblem(f"rule {rule_id}: amr:ruleNumber {number!s} is not an integer", node, _A.ruleNumber)
        strategy = _require(graph, node, _A.recommendsStrategy)
        if strategy not in strategies:
            raise RuleProblem(
                f"rule {rule_id}: {_local(strategy)} is not an amr:RecoveryStrategy",
                node,
                _A.recommendsStrategy,
                strategy,
            )
        fields: dict[str, str] = {}
        if table.toPython() == 2:
            narrative = _require(graph, node, _A.forNarrative)
            if narrative not in narratives:
                raise RuleProblem(
                    f"rule {rule_id}: {_local(narrative)} is not a fro:FailureNarrative",
                    node,
                    _A.forNarrative,
                    narrative,
                )
            fields["narrative"] = _local(narrative)
        else:
            for field, prop, parent in _CONTEXT:
                value = _require(graph, node, prop)
                if value not in _subclasses(graph, parent):
                    raise RuleProblem(
                        f"rule {rule_id}: {_local(value)} is not a subclass of amr:{_local(parent)}", node, prop, value
                    )
                fields[field] = _local(value)
        return RecoveryRule(rule_id, table.toPython(), number.toPython(), _local(strategy), **fields)

    def table1(self, priority: str, time_constraint: str, resources: str) -> RecoveryRule | None:
        """The Table 1 rule for this task context, or None for a context Table 1 leaves out."""
        for rule in self.rules:
            if rule.table == 1 and (rule.priority, rule.time_constraint, rule.resources) == (
                priority,
                time_constraint,
                resources,
            ):
                return rule
        return None

    def table2(self, narrative: str) -> tuple[RecoveryRule, ...]:
        """The Table 2 rules for a narrative, in rule order."""
        return tuple(r for r in self.rules if r.table == 2 and r.narrative == narrative)

    def select(
        self,
        narrative: str,
        priority: str,
        time_constraint: str,
        resources: str,
        tried: frozenset[str] = frozenset(),
    ) -> RuleDecision:
        """Choose the recovery strategy for a diagnosed failure (paper-notes' *choice*).

        1. Table 2 decides by narrative: the candidates are the strategies of the
           narrative's Table 2 rules, in rule order, less those in `tried` (already
           tried for the same task and failure).
        2. One candidate: it is chosen (table 2).
        3. Several candidates (the narrative admits several strategies): the Table 1
           rule of the context (priority, time constraint, resources) refines: its
           strategy is chosen if it is a candidate (table 1); otherwise, and for the
           two contexts Table 1 leaves out, the first candidate (table 2).
        4. No candidate left (the narrative's strategies were all tried): the Table 1
           rule of the context is chosen if its strategy was not tried (table 1).
        5. Otherwise the rule for amr:AllStrategiesTried (Table 2, rule 5: CallHelp);
           it is the last resort and is chosen even if tried before.
        A narrative of AllStrategiesTried goes straight to step 5.
        """
        self._check(narrative, priority, time_constraint, resources, tried)
        context = self.table1(priority, time_constraint, resources)
        context_text = f"{priority}/{time_constraint}/{resources}"
        rules = self.table2(narrative) if narrative != ALL_STRATEGIES_TRIED else ()
        candidates: list[RecoveryRule] = []
        for rule in rules:
            if rule.strategy not in tried and all(c.strategy != rule.strategy for c in candidates):
                candidates.append(rule)
        if len(candidates) == 1:
            rule = candidates[0]
            return RuleDecision(rule.strategy, rule.rule_id, 2, f"narrative {narrative} -> {rule.strategy}")
        if candidates:
            if context is not None and any(c.strategy == context.strategy for c in candidates):
                return RuleDecision(
                    context.strategy,
                    context.rule_id,
                    1,
                    f"narrative {narrative} admits {', '.join(c.strategy for c in candidates)}; "
                    f"context {context_text} -> {context.strategy}",
                )
            rule = candidates[0]
            why = "not in Table 1" if context is None else f"-> {context.strategy}, not admitted"
            return RuleDecision(
                rule.strategy,
                rule.rule_id,
                2,
                f"narrative {narrative} admits {', '.join(c.strategy for c in candidates)}; "
                f"context {context_text} {why}; first in Table 2",
            )
        if rules and context is not None and context.strategy not in tried:
            return RuleDecision(
                context.strategy,
                context.rule_id,
                1,
                f"narrative {narrative}: {', '.join(sorted({r.strategy for r in rules}))} already tried; "
                f"context {context_text} -> {context.strategy}",
            )
        last = self.table2(ALL_STRATEGIES_TRIED)[0]
        return RuleDecision(
            last.strategy,
            last.rule_id,
            2,
            f"narrative {narrative}: tried {', '.join(sorted(tried)) or 'nothing'}; "
            f"no strategy left -> {last.strategy}",
        )

    def _check(self, narrative, priority, time_constraint, resources, tried) -> None:
        if narrative not in self.narratives:
            raise OntologyError(f"unknown narrative {narrative!r} (known: {', '.join(sorted(self.narratives))})")
        for field, value in (("priority", priority), ("time_constraint", time_constraint), ("resources", resources)):
            known = self.context_values[field]
            if value not in known:
                raise OntologyError(f"unknown {field} {value!r} (known: {', '.join(sorted(known))})")
        unknown = sorted(set(tried) - self.strategies)
        if unknown:
            raise OntologyError(f"unknown strategies in tried: {', '.join(unknown)}")
