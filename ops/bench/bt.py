"""Benchmark: ticks/s of a 51-node tree, ours (transitions recorded) next to py_trees; scripts; the BT.CPP corpus.

The tree: ReactiveSequence(condition, Sequence(48 immediate-success actions)),
ticked to SUCCESS each round, so every node starts and resets every tick.
py_trees ticks the equivalent tree (Sequence memory=False / memory=True).
Script cost: a Sequence of 20 `Script` nodes (`n := n + 1`) against the same
Sequence of 20 AlwaysSuccess, per Script tick. Corpus: BehaviorTree.CPP's
own documents (tests/bt/btcpp/) loaded and ticked as BT.CPP 4.10 did.
Prints one line per figure: `name: value unit`.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import py_trees

from orchestrator.bt import (
    SUCCESS,
    Blackboard,
    Condition,
    ReactiveSequence,
    Registry,
    Sequence,
    StatefulAction,
    Tree,
    load_tree,
)

ACTIONS = 48
ROUNDS = 3
SECONDS = 1.0


class Ready(Condition):
    __slots__ = ()
    registration_id = "Ready"

    def check(self) -> bool:
        return True


class Instant(StatefulAction):
    __slots__ = ()
    registration_id = "Instant"

    def on_start(self):
        return SUCCESS


def ours() -> tuple[callable, int]:
    tree = Tree(ReactiveSequence(Ready(), Sequence(*(Instant() for _ in range(ACTIONS)))), tree_id="Bench")
    recorded = []

    def tick() -> None:
        recorded.append(len(tree.tick()))
        if len(recorded) > 10_000:
            recorded.clear()

    tick()
    assert tree.status is SUCCESS
    return tick, len(tree.tick())


def theirs() -> callable:
    children = [py_trees.behaviours.Success(name=f"a{i}") for i in range(ACTIONS)]
    root = py_trees.composites.Sequence(
        name="root",
        memory=False,
        children=[
            py_trees.behaviours.Success(name="cond"),
            py_trees.composites.Sequence(name="seq", memory=True, children=children),
        ],
    )
    root.setup_with_descendants()
    root.tick_once()
    assert root.status == py_trees.common.Status.SUCCESS
    return root.tick_once


def rate(tick: callable) -> float:
    best = 0.0
    for _ in range(ROUNDS):
        n = 0
        # Benchmarks may read the wall clock; decision code never does.
        start = time.perf_counter()
        while True:
            for _ in range(200):
                tick()
            n += 200
            elapsed = time.perf_counter() - start
            if elapsed >= SECONDS:
                break
        best = max(best, n / elapsed)
    return best


SCRIPTS = 20


def scripted(leaf: str) -> callable:
    body = "".join(leaf for _ in range(SCRIPTS))
    xml = f'<root BTCPP_format="4"><BehaviorTree ID="S"><Sequence>{body}</Sequence></BehaviorTree></root>'
    tree = load_tree(xml, Registry(), blackboard=Blackboard({"n": 0}))
    tree.tick()
    assert tree.status is SUCCESS
    return tree.tick


def corpus() -> tuple[int, int, int, int]:
    """(documents BT.CPP loads that tick identically here, how many it loads, refused by both, refused by BT.CPP)."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
    from tests.bt import corpus as btcpp

    want = btcpp.expected()
    same_loaded = loaded = same_refused = refused = 0
    for path in btcpp.documents():
        expected = want[btcpp.key(path)]
        agrees = btcpp.agrees(expected, btcpp.traces(path))
        if "rejected" in expected:
            refused += 1
            same_refused += agrees
        else:
            loaded += 1
            same_loaded += agrees
    return same_loaded, loaded, same_refused, refused


def main() -> None:
    global ROUNDS, SECONDS
    if "--quick" in sys.argv:  # one short round each
        ROUNDS, SECONDS = 1, 0.2
    tick, transitions = ours()
    ours_rate = rate(tick)
    py_rate = rate(theirs())
    script_rate = rate(scripted('<Script code="n := n + 1"/>'))
    plain_rate = rate(scripted("<AlwaysSuccess/>"))
    same_loaded, loaded, same_refused, refused = corpus()
    nodes = ACTIONS + 3
    print(f"bt ticks/s ({nodes} nodes, {transitions} transitions recorded per tick): {ours_rate:.0f} ticks/s")
    print(f"py_trees ticks/s ({nodes} nodes, same run): {py_rate:.0f} ticks/s")
    print(f"bt per node: {1e6 / ours_rate / nodes:.2f} us")
    print(f"py_trees per node: {1e6 / py_rate / nodes:.2f} us")
    print(f"bt speed-up over py_trees: {ours_rate / py_rate:.2f} x")
    per_script = (1 / script_rate - 1 / plain_rate) / SCRIPTS * 1e6
    print(f"Script node tick ({SCRIPTS} per tree, 'n := n + 1'): {1e6 / script_rate / SCRIPTS:.2f} us")
    print(f"Script evaluation over an AlwaysSuccess tick: {per_script:.2f} us")
    print(f"BT.CPP corpus, documents BT.CPP loads, loaded and ticked identically: {same_loaded} / {loaded} documents")
    print(f"BT.CPP corpus, documents BT.CPP refuses, refused here too: {same_refused} / {refused} documents")


if __name__ == "__main__":
    main()
