"""Benchmark: ticks/s of a 50-node tree, ours (transitions recorded) next to py_trees.

The tree: ReactiveSequence(condition, Sequence(48 immediate-success actions)),
ticked to SUCCESS each round, so every node starts and resets every tick.
py_trees ticks the equivalent tree (Sequence memory=False / memory=True).
Prints one line per figure: `name: value unit`.
"""

from __future__ import annotations

import time

import py_trees

from orchestrator.bt import SUCCESS, Condition, ReactiveSequence, Sequence, StatefulAction, Tree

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


def main() -> None:
    tick, transitions = ours()
    ours_rate = rate(tick)
    py_rate = rate(theirs())
    nodes = ACTIONS + 3
    print(f"bt ticks/s ({nodes} nodes, {transitions} transitions recorded per tick): {ours_rate:.0f} ticks/s")
    print(f"py_trees ticks/s ({nodes} nodes, same run): {py_rate:.0f} ticks/s")
    print(f"bt per node: {1e6 / ours_rate / nodes:.2f} us")
    print(f"py_trees per node: {1e6 / py_rate / nodes:.2f} us")
    print(f"bt speed-up over py_trees: {ours_rate / py_rate:.2f} x")


if __name__ == "__main__":
    main()
