"""BehaviorTree.CPP v4 XML out: a Tree (or an unbound root) as a document BT.CPP and Groot2 load.

Saving writes `<root BTCPP_format="4">`, the main tree, each SubTree once,
and a TreeNodesModel of the nodes BT.CPP does not know. It reads trees; it
does not validate or load them (xml.py).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Iterable

from orchestrator.bt.core import TreeNode, node_class
from orchestrator.bt.ports import INOUT, OUTPUT, Port, format_value
from orchestrator.bt.registry import BTCPP_BUILTIN_TYPES, Registry
from orchestrator.bt.tree import SubTree, Tree, TreeSlot


def _element(node: TreeNode, subtrees: dict[str, TreeNode]) -> ET.Element:
    if isinstance(node, SubTree):
        attrs = {"ID": node.subtree_id}
        if node.name != node.subtree_id:
            attrs["name"] = node.name
        attrs.update(node.attributes())
        subtrees.setdefault(node.subtree_id, node.children[0])
        return ET.Element("SubTree", attrs)
    attrs = {"name": node.name} if node.name != node.id else {}
    attrs.update(node.attributes())
    el = ET.Element(node.id, attrs)
    if not isinstance(node, TreeSlot):  # a slot's content is runtime data, not structure
        el.extend(_element(c, subtrees) for c in node.children)
    return el


def _port_elements(parent: ET.Element, ports: Iterable[Port]) -> None:
    for port in ports:
        tag = {OUTPUT: "output_port", INOUT: "inout_port"}.get(port.direction, "input_port")
        attrs = {"name": port.name, "type": port.groot_type}
        if port.has_default and port.default is not None:
            attrs["default"] = format_value(port.default)
        ET.SubElement(parent, tag, attrs).text = port.description or None


def _model(entries: Iterable[tuple[str, str, Iterable[Port]]]) -> ET.Element:
    model = ET.Element("TreeNodesModel")
    for kind, node_id, ports in entries:
        el = ET.SubElement(model, kind, {"ID": node_id})
        _port_elements(el, ports)
    return model


def _tostring(el: ET.Element) -> str:
    ET.indent(el, "  ")
    # ET writes "<a />"; BTCPP and Groot2 write "<a/>" (">" is escaped inside values, so this is safe).
    return ET.tostring(el, encoding="unicode").replace(" />", "/>") + "\n"


def save_tree(tree: Tree, *, model: bool = True) -> str:
    """The tree as a BTCPP v4 document (main tree, its SubTrees, and a TreeNodesModel)."""
    return _document(tree.tree_id, tree.root, tree.nodes(), model=model)


def root_document(tree_id: str, root: TreeNode, *, model: bool = False) -> str:
    """A document whose main tree `tree_id` is `root` (bound or not), e.g. a TreeSlot's content."""

    def walk(node: TreeNode) -> Iterable[TreeNode]:
        yield node
        for child in node.children:
            yield from walk(child)

    return _document(tree_id, root, walk(root), model=model)


def _document(tree_id: str, top: TreeNode, nodes: Iterable[TreeNode], *, model: bool) -> str:
    root = ET.Element("root", {"BTCPP_format": "4", "main_tree_to_execute": tree_id})
    subtrees: dict[str, TreeNode] = {}
    bt = ET.SubElement(root, "BehaviorTree", {"ID": tree_id})
    bt.append(_element(top, subtrees))
    done: set[str] = set()
    while len(done) < len(subtrees):
        for sid in [s for s in subtrees if s not in done]:
            done.add(sid)
            el = ET.SubElement(root, "BehaviorTree", {"ID": sid})
            el.append(_element(subtrees[sid], subtrees))
    if model:
        entries: dict[str, tuple[str, str, Iterable[Port]]] = {}
        for node in nodes:
            if isinstance(node, SubTree) or node.id in entries or _is_btcpp_builtin(node):
                continue
            entries[node.id] = (node.kind, node.id, node.declared_ports)
        if entries:
            root.append(_model(entries.values()))
    return _tostring(root)


def _is_btcpp_builtin(node: TreeNode) -> bool:
    return node_class(node) in BTCPP_BUILTIN_TYPES


def tree_nodes_model(registry: Registry) -> str:
    """A BTCPP v4 document holding only the TreeNodesModel of the registry's non-BTCPP nodes (for Groot2)."""
    root = ET.Element("root", {"BTCPP_format": "4"})
    root.append(_model((s.kind, s.id, s.ports) for s in (registry[i] for i in registry.ids()) if not s.btcpp_builtin))
    return _tostring(root)


__all__ = ["root_document", "save_tree", "tree_nodes_model"]
