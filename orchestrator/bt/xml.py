"""BehaviorTree.CPP v4 XML in and out: validate against a Registry, then build a Tree.

Parsing uses expat so every element keeps its line; every problem (unknown
node or port, bad value, wrong child count, unknown or recursive SubTree) is
a TreeXmlError naming source and line, raised before any node is built.
Saving writes `<root BTCPP_format="4">` with a TreeNodesModel for Groot2.
Not supported: pre/post-condition scripts (`_skipIf`, ...) and `<include>`.
"""

from __future__ import annotations

import difflib
import xml.etree.ElementTree as ET
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from xml.parsers import expat

from orchestrator.bt.core import TreeDefinitionError, TreeNode, TreeXmlError
from orchestrator.bt.ports import INOUT, OUTPUT, Blackboard, Port, blackboard_key, format_value, to_bool
from orchestrator.bt.registry import BTCPP_BUILTIN_TYPES, NodeSpec, Registry
from orchestrator.bt.tree import SubTree, Tree, TreeSlot

_EXPLICIT = ("Action", "Condition", "Control", "Decorator")  # <Action ID="x"/>, v3 / Groot1 style


@dataclass
class _El:
    tag: str
    attrs: dict[str, str]
    line: int
    children: list[_El] = field(default_factory=list)


def _parse(text: str, source: str) -> _El:
    parser = expat.ParserCreate()
    stack: list[_El] = []
    top: list[_El] = []

    def start(tag: str, attrs: dict[str, str]) -> None:
        el = _El(tag, dict(attrs), parser.CurrentLineNumber)
        (stack[-1].children if stack else top).append(el)
        stack.append(el)

    parser.StartElementHandler = start
    parser.EndElementHandler = lambda tag: stack.pop()
    try:
        parser.Parse(text, True)
    except expat.ExpatError as exc:
        raise TreeXmlError(
            f"not well-formed XML: {expat.errors.messages[exc.code]}", source=source, line=exc.lineno
        ) from None
    return top[0]


@dataclass
class _Doc:
    source: str
    trees: dict[str, _El]
    main: str | None
    registry: Registry

    def fail(self, message: str, el: _El) -> TreeXmlError:
        return TreeXmlError(message, source=self.source, line=el.line)


def _document(text: str, registry: Registry, source: str) -> _Doc:
    root = _parse(text, source)
    if root.tag != "root":
        raise TreeXmlError(f"document element is <{root.tag}>, expected <root>", source=source, line=root.line)
    fmt = root.attrs.get("BTCPP_format")
    if fmt != "4":
        raise TreeXmlError(f'<root> needs BTCPP_format="4", has {fmt!r}', source=source, line=root.line)
    doc = _Doc(source, {}, root.attrs.get("main_tree_to_execute"), registry)
    for el in root.children:
        if el.tag == "BehaviorTree":
            tid = el.attrs.get("ID")
            if not tid:
                raise doc.fail("<BehaviorTree> without ID", el)
            if tid in doc.trees:
                raise doc.fail(f"BehaviorTree {tid!r} defined twice", el)
            if len(el.children) != 1:
                raise doc.fail(f"BehaviorTree {tid!r} must have exactly one root node, has {len(el.children)}", el)
            doc.trees[tid] = el
        elif el.tag != "TreeNodesModel":
            raise doc.fail(f"unsupported element <{el.tag}> in <root>", el)
    if not doc.trees:
        raise TreeXmlError("document has no <BehaviorTree>", source=source, line=root.line)
    for tid, el in doc.trees.items():
        _validate(doc, el.children[0], (tid,))
    return doc


def _resolve(doc: _Doc, el: _El) -> tuple[str, dict[str, str]]:
    attrs = dict(el.attrs)
    tag = el.tag
    if tag in _EXPLICIT:
        tag = attrs.pop("ID", "")
        if not tag:
            raise doc.fail(f"<{el.tag}> without ID", el)
    return tag, attrs


def _validate(doc: _Doc, el: _El, stack: tuple[str, ...]) -> None:
    tag, attrs = _resolve(doc, el)
    if "/" in attrs.get("name", ""):
        raise doc.fail(f"<{tag}> name {attrs['name']!r} must not contain '/' (it separates node paths)", el)
    if tag == "SubTree":
        _validate_subtree(doc, el, attrs, stack)
        return
    spec = doc.registry.get(tag)
    if spec is None:
        near = difflib.get_close_matches(tag, doc.registry.ids(), n=1)
        hint = f" (did you mean {near[0]!r}?)" if near else ""
        raise doc.fail(f"unknown node <{tag}>{hint}", el)
    name = attrs.pop("name", None)
    label = f"<{tag}>" + (f" {name!r}" if name else "")
    for key, value in attrs.items():
        port = spec.port(key)
        if port is None:
            known = ", ".join(p.name for p in spec.ports) or "none"
            raise doc.fail(f"{label}: unknown port {key!r} (ports: {known})", el)
        _check_value(doc, el, label, spec, port, value)
    for port in spec.ports:
        if port.required and port.name not in attrs:
            raise doc.fail(f"{label}: required port {port.name!r} missing", el)
    n = len(el.children)
    low, high = spec.min_children, spec.max_children
    if n < low or (high is not None and n > high):
        want = f"exactly {low}" if low == high else f"at least {low}" if high is None else f"{low}..{high}"
        raise doc.fail(f"{label} needs {want} children, has {n}", el)
    for child in el.children:
        _validate(doc, child, stack)


def _check_value(doc: _Doc, el: _El, label: str, spec: NodeSpec, port: Port, value: str) -> None:
    ref = blackboard_key(value)
    if ref is not None:
        if spec.literal_ports and port.name not in spec.blackboard_ports:
            raise doc.fail(f"{label}: port {port.name!r} takes a literal, not a blackboard reference {value!r}", el)
        if not ref:
            raise doc.fail(f"{label}: port {port.name!r} has an empty blackboard reference", el)
        return
    if port.direction == OUTPUT:
        raise doc.fail(f"{label}: output port {port.name!r} needs a {{key}} reference, got {value!r}", el)
    try:
        port.convert(value)
    except (TypeError, ValueError):
        raise doc.fail(f"{label}: port {port.name!r}={value!r} is not a valid {port.groot_type}", el) from None


def _validate_subtree(doc: _Doc, el: _El, attrs: dict[str, str], stack: tuple[str, ...]) -> None:
    sid = attrs.get("ID")
    if not sid:
        raise doc.fail("<SubTree> without ID", el)
    if sid not in doc.trees:
        raise doc.fail(f"<SubTree ID={sid!r}>: no BehaviorTree with that ID (have: {', '.join(doc.trees)})", el)
    if sid in stack:
        raise doc.fail(f"<SubTree ID={sid!r}> is recursive: {' -> '.join(stack + (sid,))}", el)
    if el.children:
        raise doc.fail(f"<SubTree ID={sid!r}> must not have children", el)
    if "_autoremap" in attrs:
        try:
            to_bool(attrs["_autoremap"])
        except ValueError:
            raise doc.fail(f"<SubTree ID={sid!r}>: _autoremap={attrs['_autoremap']!r} is not a boolean", el) from None
    for key in attrs:
        if key.startswith("_") and key != "_autoremap":
            raise doc.fail(f"<SubTree ID={sid!r}>: unsupported attribute {key!r}", el)
    _validate(doc, doc.trees[sid].children[0], stack + (sid,))


def _build(doc: _Doc, el: _El) -> TreeNode:
    tag, attrs = _resolve(doc, el)
    try:
        if tag == "SubTree":
            sid = attrs.pop("ID")
            name = attrs.pop("name", None)
            auto = to_bool(attrs.pop("_autoremap", "false"))
            child = _build(doc, doc.trees[sid].children[0])
            node: TreeNode = SubTree(child, sid, remap=attrs, autoremap=auto, name=name)
        else:
            name = attrs.pop("name", None)
            children = [_build(doc, c) for c in el.children]
            node = doc.registry.build(tag, name, attrs, children)
    except TreeDefinitionError as exc:
        raise doc.fail(str(exc), el) from None
    node.line = el.line
    return node


def _main_id(doc: _Doc, main_tree: str | None) -> str:
    tid = main_tree or doc.main
    if tid is None:
        if len(doc.trees) > 1:
            raise TreeXmlError(
                f"several BehaviorTrees ({', '.join(doc.trees)}) and no main_tree_to_execute", source=doc.source, line=1
            )
        tid = next(iter(doc.trees))
    if tid not in doc.trees:
        raise TreeXmlError(f"main tree {tid!r} is not defined", source=doc.source, line=1)
    return tid


def load_root(
    xml: str, registry: Registry, *, source: str = "<string>", main_tree: str | None = None
) -> tuple[str, TreeNode]:
    """Validate a document and build its main tree's root, unbound (for `TreeSlot.install`)."""
    doc = _document(xml, registry, source)
    tid = _main_id(doc, main_tree)
    return tid, _build(doc, doc.trees[tid].children[0])


def load_tree(
    xml: str,
    registry: Registry,
    *,
    source: str = "<string>",
    main_tree: str | None = None,
    blackboard: Blackboard | None = None,
    context: Any = None,
    clock: Callable[[], float] | None = None,
) -> Tree:
    """Validate a BTCPP v4 document against `registry`, then build its main tree."""
    tid, root = load_root(xml, registry, source=source, main_tree=main_tree)
    try:
        return Tree(root, tree_id=tid, blackboard=blackboard, context=context, clock=clock)
    except TreeDefinitionError as exc:
        raise TreeXmlError(str(exc), source=source, line=root.line) from None


def load_tree_file(path: str | Path, registry: Registry, **kwargs: Any) -> Tree:
    """`load_tree` on a file; errors name the file."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise TreeXmlError(f"cannot read: {exc.strerror}", source=str(p)) from None
    return load_tree(text, registry, source=str(p), **kwargs)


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
        if port.has_default:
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
    root = ET.Element("root", {"BTCPP_format": "4", "main_tree_to_execute": tree.tree_id})
    subtrees: dict[str, TreeNode] = {}
    bt = ET.SubElement(root, "BehaviorTree", {"ID": tree.tree_id})
    bt.append(_element(tree.root, subtrees))
    done: set[str] = set()
    while len(done) < len(subtrees):
        for sid in [s for s in subtrees if s not in done]:
            done.add(sid)
            el = ET.SubElement(root, "BehaviorTree", {"ID": sid})
            el.append(_element(subtrees[sid], subtrees))
    if model:
        entries: dict[str, tuple[str, str, Iterable[Port]]] = {}
        for node in tree.nodes():
            if isinstance(node, SubTree) or node.id in entries or _is_btcpp_builtin(node):
                continue
            ports = getattr(node, "declared_ports", type(node).ports)
            entries[node.id] = (node.kind, node.id, ports)
        if entries:
            root.append(_model(entries.values()))
    return _tostring(root)


def _is_btcpp_builtin(node: TreeNode) -> bool:
    return type(node) in BTCPP_BUILTIN_TYPES


def tree_nodes_model(registry: Registry) -> str:
    """A BTCPP v4 document holding only the TreeNodesModel of the registry's non-BTCPP nodes (for Groot2)."""
    root = ET.Element("root", {"BTCPP_format": "4"})
    root.append(_model((s.kind, s.id, s.ports) for s in (registry[i] for i in registry.ids()) if not s.btcpp_builtin))
    return _tostring(root)
