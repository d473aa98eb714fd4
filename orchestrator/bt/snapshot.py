"""Snapshots of a tree's state, and restoring one into a freshly loaded copy of the same tree.

A snapshot is plain JSON data: each node's status, type and memory (its own
`_memory` hook) by path, every blackboard's entries and write counts, the
tick and write counters, and for each TreeSlot the XML of the tree it holds.
Restoring rebuilds the slots' trees first (with the tree's registry), then
checks the shape path by path. It stores nothing and reads no clock.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

from orchestrator.bt.core import Status, TreeExecutionError
from orchestrator.bt.tree import Tree, TreeSlot

FORMAT = 1


def _json_checked(where: str, value: Any) -> Any:
    try:
        json.dumps(value, allow_nan=True)
    except (TypeError, ValueError) as exc:
        raise TreeExecutionError(where, f"not JSON-serialisable for a snapshot: {exc}") from None
    return value


def snapshot_tree(tree: Tree) -> dict[str, Any]:
    """The tree's state (see module docstring); TreeExecutionError naming what is not JSON data."""
    from orchestrator.bt.xml_save import root_document

    nodes: dict[str, Any] = {}
    slots: dict[str, Any] = {}
    for node in tree.nodes():
        nodes[node.path] = {
            "id": node.id,
            "status": node.status.name,
            "memory": _json_checked(node.path, node._memory()),
        }
        if isinstance(node, TreeSlot):
            installed = node.installed
            slots[node.path] = None if installed is None else root_document("InstalledTree", installed)
    boards: dict[str, Any] = {}
    seen: dict[int, str] = {}
    for owner, board in tree.subtree_blackboards().items():
        if id(board) in seen:
            boards[owner] = {"same_as": seen[id(board)]}
            continue
        seen[id(board)] = owner
        state = board.state()
        for key, value in state["entries"].items():
            _json_checked(f"{tree.tree_id} blackboard {owner or '<tree>'}: entry {key!r}", value)
        boards[owner] = state
    return {
        "format": FORMAT,
        "tree_id": tree.tree_id,
        "tick_count": tree.tick_count,
        "writes": tree.writes,
        "woken": tree.woken,
        "nodes": nodes,
        "blackboards": boards,
        "slots": slots,
    }


def restore_tree(tree: Tree, snapshot: Mapping[str, Any]) -> None:
    """Restore `snapshot_tree`'s output into `tree`, a fresh copy loaded from the same XML and registry."""
    from orchestrator.bt.xml import load_root

    if snapshot.get("format") != FORMAT:
        raise TreeExecutionError(tree.tree_id, f"snapshot format {snapshot.get('format')!r} is not {FORMAT}")
    if snapshot["tree_id"] != tree.tree_id:
        raise TreeExecutionError(tree.tree_id, f"snapshot is of tree {snapshot['tree_id']!r}")
    for path, xml in snapshot["slots"].items():
        slot = _node(tree, path)
        if not isinstance(slot, TreeSlot):
            raise TreeExecutionError(path, f"snapshot has a TreeSlot here, the tree has {slot.id}")
        if slot.installed is not None:
            slot.clear()
        if xml is not None:
            if tree.registry is None:
                raise TreeExecutionError(
                    path, "restoring a TreeSlot's tree needs the tree's registry (load_tree sets it)"
                )
            slot.install(load_root(xml, tree.registry, source=f"snapshot of {path}")[1])
    want = snapshot["nodes"]
    have = {n.path: n for n in tree.nodes()}
    for path in want:
        if path not in have:
            raise TreeExecutionError(path, "the snapshot has a node here, the tree has none")
    for path, node in have.items():
        if path not in want:
            raise TreeExecutionError(path, "the tree has a node here, the snapshot has none")
        if want[path]["id"] != node.id:
            raise TreeExecutionError(path, f"the snapshot has a {want[path]['id']} here, the tree a {node.id}")
    boards = tree.subtree_blackboards()
    for owner, state in snapshot["blackboards"].items():
        if owner not in boards:
            raise TreeExecutionError(owner or tree.tree_id, "the snapshot has a blackboard the tree does not")
        if "same_as" not in state:
            boards[owner].restore_state(state)
    for path, node in have.items():
        entry = want[path]
        node.status = Status[entry["status"]]
        node._restore_memory(dict(entry["memory"]))
    tree.tick_count = int(snapshot["tick_count"])
    tree.writes = int(snapshot["writes"])
    tree.woken = bool(snapshot["woken"])
    tree._log.clear()


def _node(tree: Tree, path: str) -> Any:
    try:
        return tree.node(path)
    except KeyError:
        raise TreeExecutionError(path, "the snapshot has a node here, the tree has none") from None


__all__ = ["restore_tree", "snapshot_tree"]
