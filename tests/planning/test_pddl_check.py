from dataclasses import replace

import pytest

from orchestrator.errors import PlanningError
from orchestrator.planning.manager import build_problem, check_task
from orchestrator.planning.pddl_check import parse_domain, parse_problem
from orchestrator.planning.problem import build_task, domain_file


def _domain_text() -> str:
    with open(domain_file(), encoding="utf-8") as handle:
        return handle.read()


def test_shipped_domain_parses_with_the_papers_actions():
    domain = parse_domain(_domain_text(), domain_file())
    assert {a.name for a in domain.actions} == {
        "undock",
        "move_base",
        "wait_until_loading",
        "wait_until_unload",
        "dock",
    }
    assert set(domain.types) == {"location", "robot", "component"}


def test_generated_problem_parses_against_the_domain(world_4_2):
    parsed = check_task(build_problem(world_4_2))
    assert {str(o.name) for o in parsed.problem.objects} >= {"idmind", "box_1", "cylinder_1", "dock"}


def test_domain_syntax_error_names_file_line_and_column():
    broken = _domain_text().replace(":precondition (docked ?r)", ":precondition (docked ?r", 1)
    with pytest.raises(PlanningError, match=r"^my/domain.pddl:\d+:\d+: PDDL syntax error in domain"):
        parse_domain(broken, "my/domain.pddl")


def test_syntax_error_line_is_the_broken_line():
    lines = _domain_text().splitlines()
    index = next(i for i, line in enumerate(lines) if ":action dock" in line)
    lines[index] = lines[index].replace(":action dock", ":action dock :oops")
    with pytest.raises(PlanningError) as info:
        parse_domain("\n".join(lines), "d.pddl")
    assert info.value.args[0].startswith(f"d.pddl:{index + 1}:")


def test_problem_syntax_error_names_the_problem(world_4_1):
    task = build_task(world_4_1)
    domain = parse_domain(task.domain_text, task.domain_file)
    with pytest.raises(PlanningError, match=r"^<problem case_4_1>:\d+:\d+: PDDL syntax error in problem"):
        parse_problem(task.problem_text.replace("(:init", "(:init (", 1), task.problem_file, domain)


def test_problem_with_undeclared_predicate_names_the_line(world_4_1):
    task = build_task(world_4_1)
    domain = parse_domain(task.domain_text, task.domain_file)
    text = task.problem_text.replace("(docked idmind)\n", "(charged idmind)\n", 1)
    line = text.splitlines().index("    (charged idmind)") + 1
    with pytest.raises(PlanningError, match=rf"^p.pddl:{line}: predicate 'charged' is not declared"):
        parse_problem(text, "p.pddl", domain)


def test_problem_with_wrong_arity_is_rejected(world_4_1):
    task = build_task(world_4_1)
    domain = parse_domain(task.domain_text, task.domain_file)
    text = task.problem_text.replace("(docked idmind)", "(docked idmind dock)", 1)
    with pytest.raises(PlanningError, match="has 2 arguments, 'docked' takes 1"):
        parse_problem(text, "p.pddl", domain)


def test_problem_for_another_domain_is_rejected(world_4_1):
    task = build_task(world_4_1)
    domain = parse_domain(task.domain_text, task.domain_file)
    text = task.problem_text.replace("(:domain amr_logistics)", "(:domain blocksworld)")
    with pytest.raises(PlanningError, match="problem is for domain 'blocksworld', not 'amr_logistics'"):
        parse_problem(text, "p.pddl", domain)


def test_domain_whose_parameters_differ_from_the_port_table_is_rejected(world_4_1, tmp_path):
    path = tmp_path / "domain.pddl"
    path.write_text(
        _domain_text()
        .replace("(?source ?destination - location ?r - robot)", "(?from ?to - location ?r - robot)")
        .replace("?source", "?from")
        .replace("?destination", "?to")
    )
    with pytest.raises(PlanningError, match="PDDL action 'move_base' has parameters \\?from \\?to \\?r"):
        build_problem(world_4_1, str(path))


def test_undeclared_predicate_in_an_action_names_its_line():
    text = _domain_text()
    broken = text.replace(
        "(docked ?r)\n    :effect (and (not (docked ?r)) (undocked ?r)",
        "(charged ?r)\n    :effect (and (not (docked ?r)) (undocked ?r)",
        1,
    )
    line = broken.splitlines().index("    :precondition (charged ?r)") + 1
    with pytest.raises(
        PlanningError,
        match=rf"^d.pddl:{line}: action 'undock' uses \(charged \?r\); "
        "predicate 'charged' is not declared",
    ):
        parse_domain(broken, "d.pddl")


def test_wrong_predicate_arity_in_an_action_names_the_action_line():
    broken = _domain_text().replace("(hand-empty ?r))\n    :effect", "(hand-empty ?r ?l))\n    :effect", 1)
    line = next(i for i, l in enumerate(broken.splitlines(), 1) if "(hand-empty ?r ?l)" in l)
    with pytest.raises(PlanningError, match=rf"^d.pddl:{line}: action 'wait_until_loading' .* takes 1 arguments"):
        parse_domain(broken, "d.pddl")


def test_library_validation_error_names_the_line_of_the_culprit():
    broken = _domain_text().replace(
        "?r - robot)\n    :precondition (docked", "?r - drone)\n    :precondition (docked", 1
    )
    line = next(i for i, l in enumerate(broken.splitlines(), 1) if "drone" in l)
    with pytest.raises(PlanningError, match=rf"^d.pddl:{line}: invalid PDDL domain: types \['drone'\]"):
        parse_domain(broken, "d.pddl")


def test_duplicate_type_is_a_pddl_error_not_a_crash():
    broken = _domain_text().replace("(:types location robot component)", "(:types location robot component location)")
    with pytest.raises(PlanningError, match="duplicate name 'location'"):
        parse_domain(broken, "d.pddl")


def test_a_problem_differing_only_in_its_generated_name_is_not_parsed_again(world_4_1, monkeypatch):
    from orchestrator.planning import pddl_check

    domain = parse_domain(_domain_text(), domain_file())
    text = build_task(replace(world_4_1, name="m41_problem")).problem_text  # as planning_world names it
    first = parse_problem(text, "p.pddl", domain)

    def parse_again(*args):
        raise RuntimeError("parsed again")

    monkeypatch.setattr(pddl_check, "_parse", parse_again)
    again = parse_problem(text.replace("m41_problem", "m0099_problem", 1), "p.pddl", domain)
    assert again.name == "m0099_problem"
    assert (again.objects, again.init, again.goal, again.metric) == (
        first.objects,
        first.init,
        first.goal,
        first.metric,
    )
    with pytest.raises(RuntimeError, match="parsed again"):  # any other change is parsed
        parse_problem(text.replace("(:init", "(:init\n    (docked idmind)", 1), "p.pddl", domain)
