"""BehaviorTree.CPP 4.10's own XML documents load (or are refused) and tick here as they did in BT.CPP.

`expected.json` is what BT.CPP 4.10 did with each document of tests/bt/btcpp/
under the harness described in tests/bt/corpus.py; this test runs the same
harness on this engine. The documents where the two differ are listed in
DIFFERENT with the reason; the test also checks they still differ, so the list
stays true.
"""

from __future__ import annotations

import pytest

from orchestrator.bt import RUNNING, Blackboard, Registry, StatefulAction, Status, load_tree
from tests.bt import corpus

#: Documents that behave differently here, and why (see README "Behavior trees", known differences).
_SET_TWICE = (
    "BT.CPP's SetBlackboard writes a BT::Any, after which the entry has that type (unless a typed port "
    "gave it one; the harness's dummy ports are untyped): a later SetBlackboard of a literal to it tries to "
    "parse the text as BT::Any and throws. Here the later write succeeds"
)
DIFFERENT = {
    "inline/tests/gtest_blackboard.cpp/05.xml": _SET_TWICE,
    "inline/tests/gtest_blackboard.cpp/10.xml": _SET_TWICE,
    "inline/tests/gtest_port_type_rules.cpp/07.xml": _SET_TWICE,
    "inline/tests/gtest_port_type_rules.cpp/08.xml": _SET_TWICE,
    "inline/tests/gtest_port_type_rules.cpp/09.xml": _SET_TWICE,
    "inline/tests/gtest_subtree.cpp/10.xml": _SET_TWICE,
    "inline/tests/gtest_parallel.cpp/05.xml": "a Retry that wakes the tree on every pass: BT.CPP spins in wall time "
    "until a Sleep elsewhere ends, here one tick re-ticks at most 64 times (sim time stands still)",
}
WANT = corpus.expected()
DOCUMENTS = corpus.documents()


def test_the_corpus_is_every_document_of_btcpp_examples_and_tests():
    assert len(DOCUMENTS) == len(WANT) == 328
    assert {corpus.key(p) for p in DOCUMENTS} == set(WANT)
    assert (corpus.HERE / "LICENSE").read_text().startswith("The MIT License")


@pytest.mark.parametrize("path", DOCUMENTS, ids=corpus.key)
def test_document_loads_and_ticks_as_in_btcpp(path):
    key = corpus.key(path)
    want, got = WANT[key], corpus.traces(path)
    if "crashed" in want:  # BT.CPP threw from a destructor (std::terminate) after the tick raised
        assert got.get("traces") and all(t.endswith("|E") for t in got["traces"])
        return
    if key in DIFFERENT:
        assert not corpus.agrees(want, got), f"{key} now agrees with BT.CPP: drop it from DIFFERENT"
        return
    assert corpus.agrees(want, got), f"{key}: BT.CPP {want}, here {got}"


def test_documents_btcpp_refuses_are_listed_with_why():
    listed = (corpus.HERE / "REJECTED.md").read_text()
    for key, want in WANT.items():
        if "rejected" in want:
            assert f"`{key}`" in listed and want["rejected"][:60] in listed


def test_while_turning_false_halts_and_runs_on_halted_as_gtest_preconditions_449():
    # gtest_preconditions.cpp:449 with its blackboard (A=1, B=0) and KeepRunning (always RUNNING).
    class KeepRunning(StatefulAction):
        __slots__ = ()

        def on_start(self) -> Status:
            return RUNNING

        def on_running(self) -> Status:
            return RUNNING

    reg = Registry()
    reg.register(KeepRunning)
    xml = (corpus.HERE / "inline/tests/gtest_preconditions.cpp/12.xml").read_text()
    tree = load_tree(xml, reg, blackboard=Blackboard({"A": 1, "B": 0}))
    tree.tick()
    assert tree.last_status is RUNNING and tree.blackboard["B"] == 0
    tree.blackboard["A"] = 0
    tree.tick()
    assert tree.blackboard["B"] == 69 and tree.last_status is Status.SKIPPED
