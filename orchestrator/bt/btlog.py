"""Groot2 log files: BehaviorTree.CPP's FileLogger2 format (`.btlog`), written from recorded transitions.

The layout is FileLogger2's (bt_file_logger_v2.cpp, BT.CPP 4.10): the text
`BTCPP4-FileLogger2`, protocol byte 1, the tree's XML as BT.CPP's
`WriteTreeToXML(tree, true, true)` writes it (every node with its `_uid`, each
subtree instance with its `_fullpath`, the models of every registered node),
its length before it as int32 LE, the first timestamp (int64 LE, µs), then 9
bytes per transition: 6 bytes µs since the first timestamp, 2 bytes uid, 1
byte new status. It encodes; it reads no store and no clock.
"""

from __future__ import annotations

import struct
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from orchestrator.bt.core import POST_CONDITIONS, PRE_CONDITIONS, Status, TreeNode
from orchestrator.bt.ports import INPUT, OUTPUT, Port, blackboard_key, format_value
from orchestrator.bt.registry import NodeSpec, Registry
from orchestrator.bt.tree import SubTree, Tree, TreeSlot

MAGIC = b"BTCPP4-FileLogger2"
PROTOCOL = 1
_ATTR_ESCAPES = {'"': "&quot;", "&": "&amp;", "'": "&apos;", "<": "&lt;", ">": "&gt;"}
_TEXT_ESCAPES = {"&": "&amp;", "<": "&lt;", ">": "&gt;"}


@dataclass(frozen=True, slots=True)
class LogRecord:
    """One FileLogger2 transition: µs since the first timestamp, node uid, the status it went to."""

    offset_us: int
    uid: int
    status: Status


def encode(xml: str, first_timestamp_us: int, records: Iterable[LogRecord]) -> bytes:
    """A whole `.btlog` file: header, XML, first timestamp, then each record."""
    body = xml.encode("utf-8")
    out = bytearray(MAGIC)
    out.append(PROTOCOL)
    out += struct.pack("<i", len(body))
    out += body
    out += struct.pack("<q", first_timestamp_us)
    for r in records:
        if not 0 <= r.offset_us < 1 << 48:
            raise ValueError(f"transition at {r.offset_us} us does not fit FileLogger2's 6-byte offset")
        if not 0 < r.uid < 1 << 16:
            raise ValueError(f"uid {r.uid} does not fit FileLogger2's 2 bytes")
        out += r.offset_us.to_bytes(6, "little") + r.uid.to_bytes(2, "little") + bytes((int(r.status),))
    return bytes(out)


# -- WriteTreeToXML ------------------------------------------------------------------
class _Printer:
    """The few tinyxml2 XMLPrinter rules WriteTreeToXML output depends on (4-space indent, `<a/>`, entities)."""

    def __init__(self) -> None:
        self.lines: list[str] = []

    @staticmethod
    def attrs(items: Sequence[tuple[str, str]]) -> str:
        return "".join(f' {k}="{"".join(_ATTR_ESCAPES.get(c, c) for c in v)}"' for k, v in items)

    def element(self, depth: int, tag: str, items: Sequence[tuple[str, str]], text: str | None = None) -> None:
        pad = "    " * depth
        if text:
            body = "".join(_TEXT_ESCAPES.get(c, c) for c in text)
            self.lines.append(f"{pad}<{tag}{self.attrs(items)}>{body}</{tag}>")
        else:
            self.lines.append(f"{pad}<{tag}{self.attrs(items)}/>")

    def open(self, depth: int, tag: str, items: Sequence[tuple[str, str]]) -> None:
        self.lines.append(f"{'    ' * depth}<{tag}{self.attrs(items)}>")

    def close(self, depth: int, tag: str) -> None:
        self.lines.append(f"{'    ' * depth}</{tag}>")


def _default_text(port: Port) -> str:
    return "" if not port.has_default or port.default is None else format_value(port.default)


def _port_attributes(node: TreeNode) -> list[tuple[str, str]]:
    """Ports in the order BT.CPP's config maps yield them: defaults filled in (last declared first), then the given ones.

    That is libstdc++'s unordered_map order when no two names share a bucket
    (each new entry goes to the front); Groot2 reads attributes by name.
    """
    given = node._given
    defaults, inputs, outputs = [], [], []
    for port in node.declared_ports:
        if port.name in given:
            continue
        value = _default_text(port)
        if value and port.direction != OUTPUT:
            defaults.append((port.name, value))
        elif value and blackboard_key(value) is not None:
            outputs.append((port.name, value))
    declared = {p.name: p for p in node.declared_ports}
    for name, value in given.items():
        given_port = declared.get(name)
        if given_port is None or given_port.direction != OUTPUT:
            inputs.append((name, value))
        else:
            outputs.append((name, value))
    return defaults[::-1] + inputs + outputs


def _conditions(node: TreeNode) -> list[tuple[str, str]]:
    texts = node.conditions
    return [(a, texts[a]) for a in PRE_CONDITIONS + POST_CONDITIONS if a in texts]


class TreeXml:
    """A tree's nodes numbered and written as BT.CPP's WriteTreeToXML(tree, add_metadata=true, add_builtin_models=true).

    `uids` maps each node path to its uid (1, 2, ... in BT.CPP's creation order,
    depth first). Trees installed in TreeSlots are added with `add_tree`: each
    becomes one more `<BehaviorTree>` (its `_fullpath` the slot's), its nodes
    numbered after those before it.
    """

    def __init__(self, tree: Tree, registry: Registry) -> None:
        self.registry = registry
        self.uids: dict[str, int] = {}
        self._sections: list[list[str]] = []
        self._add(tree.tree_id, "", tree.root, "")

    def add_tree(self, tree_id: str, fullpath: str, root: TreeNode) -> dict[str, int]:
        """Number and write an extra tree (e.g. a dispatched plan); its path -> uid map."""
        before = set(self.uids)
        self._add(tree_id, fullpath, root, fullpath + "/")
        return {p: u for p, u in self.uids.items() if p not in before}

    def _add(self, tree_id: str, fullpath: str, root: TreeNode, prefix: str) -> None:
        # Sections are listed in creation order: a subtree's comes right after the tree that holds it.
        printer = _Printer()
        self._sections.append(printer.lines)
        printer.open(1, "BehaviorTree", [("ID", tree_id), ("_fullpath", fullpath)])
        self._node(printer, root, 2, prefix)
        printer.close(1, "BehaviorTree")

    def _node(self, printer: _Printer, node: TreeNode, depth: int, prefix: str) -> None:
        uid = len(self.uids) + 1
        self.uids[node.path] = uid
        if isinstance(node, SubTree):
            name_path = prefix + node.name + (f"::{uid}" if node.name == node.subtree_id else "")
            items = [("ID", node.subtree_id), ("_fullpath", name_path), ("_uid", str(uid))]
            printer.element(depth, "SubTree", items + list(node.remap.items()) + _conditions(node))
            self._add(node.subtree_id, name_path, node.children[0], name_path + "/")
            return
        items = [("name", node.name), ("_uid", str(uid))] + _port_attributes(node) + _conditions(node)
        children = () if isinstance(node, TreeSlot) else node.children
        if not children:
            printer.element(depth, node.id, items)
            return
        printer.open(depth, node.id, items)
        for child in children:
            self._node(printer, child, depth + 1, prefix)
        printer.close(depth, node.id)

    def xml(self) -> str:
        """The whole document, as FileLogger2 embeds it."""
        lines = ['<root BTCPP_format="4">']
        for section in self._sections:
            lines.extend(section)
        lines.append("    <TreeNodesModel>")
        lines.extend(_models(self.registry))
        lines.append("    </TreeNodesModel>")
        lines.append("</root>")
        return "\n".join(lines) + "\n"


def _models(registry: Registry) -> list[str]:
    printer = _Printer()
    specs: dict[str, tuple[str, tuple[Port, ...]]] = {s.id: (s.kind, s.ports) for s in _all_specs(registry)}
    specs["SubTree"] = ("SubTree", _SUBTREE_PORTS)
    for node_id in sorted(specs):
        kind, ports = specs[node_id]
        if not ports:
            printer.element(2, kind, [("ID", node_id)])
            continue
        printer.open(2, kind, [("ID", node_id)])
        for port in ports:
            tag = {OUTPUT: "output_port", INPUT: "input_port"}.get(port.direction, "inout_port")
            items = [("name", port.name), ("type", port.groot_type)]
            default = _default_text(port)
            if default:
                items.append(("default", default))
            printer.element(3, tag, items, port.description or None)
        printer.close(2, kind)
    return printer.lines


def _all_specs(registry: Registry) -> list[NodeSpec]:
    return [registry[i] for i in registry.ids()]


def _subtree_ports() -> tuple[Port, ...]:
    return (Port("_autoremap", INPUT, bool, False, "If true, all the ports with the same name will be remapped"),)


_SUBTREE_PORTS = _subtree_ports()


__all__ = ["MAGIC", "PROTOCOL", "LogRecord", "TreeXml", "encode"]
