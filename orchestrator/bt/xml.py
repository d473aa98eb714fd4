"""BehaviorTree.CPP v4 XML in: validate against a Registry as BT.CPP 4.10 does, then build a Tree.

Parsing uses expat so every element keeps its line; every problem (unknown
node or port, bad value or script, wrong child count, unknown or recursive
SubTree, a name BT.CPP refuses) is a TreeXmlError naming source and line,
raised before any node is built. What BT.CPP only warns about (no
BTCPP_format) is a `TreeXmlWarning`. `<include path=...>` files are read
relative to the including file. Writing XML is xml_save.py.
"""

from __future__ import annotations

import difflib
import re
import threading
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from xml.parsers import expat

from orchestrator.bt.core import CONDITION_ATTRIBUTES, TreeDefinitionError, TreeNode, TreeXmlError
from orchestrator.bt.ports import OUTPUT, Blackboard, Port, blackboard_key, to_bool
from orchestrator.bt.registry import NodeSpec, Registry, model_name_problem
from orchestrator.bt.scripting import ScriptError, validate_script
from orchestrator.bt.tree import SubTree, Tree
from orchestrator.bt.xml_save import save_tree, tree_nodes_model

_EXPLICIT = ("Action", "Condition", "Control", "Decorator")  # <Action ID="x"/>, v3 / Groot1 style
#: BehaviorTree.CPP v3 names that version 4 refuses, and what they became.
_V3_NAMES = {"SequenceStar": "SequenceWithMemory", "RetryUntilSuccesful": "RetryUntilSuccessful"}
#: Ports whose literal value is a script, checked when the document loads.
_SCRIPT_PORTS = {"Script": "code", "ScriptCondition": "code", "Precondition": "if"}


class TreeXmlWarning(UserWarning):
    """BT.CPP would load the document but warn about it (e.g. no BTCPP_format)."""


@dataclass
class _El:
    tag: str
    attrs: dict[str, str]
    line: int
    source: str = "<string>"
    children: list[_El] = field(default_factory=list)


#: An `&` that starts no entity: tinyxml2 (so BT.CPP) keeps it as text, as in `code="a && b"`; expat would refuse it.
_BARE_AMPERSAND = re.compile(r"&(?!(?:[A-Za-z_][\w.-]*|#[0-9]+|#x[0-9A-Fa-f]+);)")


_ATTRIBUTE_VALUE = re.compile(r"""(=\s*)("[^"]*"|'[^']*')""")
_INDENTED_DECLARATION = re.compile(r"^(\s+)(<\?xml[^>]*\?>)")


def escape_bare_ampersands(text: str) -> str:
    """`text` as tinyxml2 reads it: a bare `&` is text (`code="a && b"`), so is `<` in a value (`_skipIf="A<2"`),
    and an XML declaration may follow whitespace."""
    # An XML declaration after whitespace (documents inlined in code): blanked, so lines keep their numbers.
    text = _INDENTED_DECLARATION.sub(lambda m: m.group(1) + " " * len(m.group(2)), text)
    text = _BARE_AMPERSAND.sub("&amp;", text)
    return _ATTRIBUTE_VALUE.sub(lambda m: m.group(1) + m.group(2).replace("<", "&lt;"), text)


def _parse(text: str, source: str) -> _El:
    text = escape_bare_ampersands(text)
    parser = expat.ParserCreate()
    stack: list[_El] = []
    top: list[_El] = []

    def start(tag: str, attrs: dict[str, str]) -> None:
        el = _El(tag, dict(attrs), parser.CurrentLineNumber, source)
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
    subtree_paths: set[str] = field(default_factory=set)
    instances: int = 0
    #: SubTree port models of the TreeNodesModel: subtree ID -> port -> default (None: none).
    subtree_models: dict[str, dict[str, str | None]] = field(default_factory=dict)
    #: False once it read an included file (which may change on disk) or warned: it is not kept for reuse.
    reusable: bool = True

    def fail(self, message: str, el: _El) -> TreeXmlError:
        return TreeXmlError(message, source=el.source, line=el.line)


#: Validated documents by (text, registry, its revision, source, base): a mission loads the same main tree and
#: the same plan trees again and again. Building reads a document and never changes it, so one serves every load.
_DOCUMENTS: dict[tuple[str, Registry, int, str, Path | None], _Doc] = {}
_DOCUMENTS_KEPT = 256
_DOCUMENTS_LOCK = threading.Lock()


def _document(text: str, registry: Registry, source: str, base: Path | None) -> _Doc:
    key = (text, registry, registry.revision, source, base)
    doc = _DOCUMENTS.get(key)
    if doc is not None:
        return doc
    doc = _Doc(source, {}, None, registry)
    _read(doc, text, source, base, (), first=True)
    if not doc.trees:
        raise TreeXmlError("document has no <BehaviorTree>", source=source, line=1)
    for tid, el in doc.trees.items():
        _validate(doc, el.children[0], (tid,))
    if doc.reusable:
        with _DOCUMENTS_LOCK:
            if len(_DOCUMENTS) >= _DOCUMENTS_KEPT:
                del _DOCUMENTS[next(iter(_DOCUMENTS))]
            _DOCUMENTS[key] = doc
    return doc


def _warn(doc: _Doc, message: str, stacklevel: int) -> None:
    # A document that warns is validated again at each load, so that each load warns.
    doc.reusable = False
    warnings.warn(message, TreeXmlWarning, stacklevel=stacklevel + 1)


def _read(doc: _Doc, text: str, source: str, base: Path | None, seen: tuple[str, ...], *, first: bool) -> None:
    root = _parse(text, source)
    if root.tag != "root":
        raise TreeXmlError(f"document element is <{root.tag}>, expected <root>", source=source, line=root.line)
    fmt = root.attrs.get("BTCPP_format")
    if fmt is None:
        _warn(doc, f'{source}:{root.line}: <root> has no BTCPP_format="4"; loading it as version 4', stacklevel=4)
    elif fmt != "4":
        _warn(doc, f'{source}:{root.line}: BTCPP_format="{fmt}"; loading it as version 4', stacklevel=4)
    if first:
        doc.main = root.attrs.get("main_tree_to_execute")
    for el in root.children:
        if el.tag == "include":
            _include(doc, el, base, seen + (source,))
    elements = len(root.children)
    for el in root.children:
        if el.tag == "BehaviorTree":
            tid = el.attrs.get("ID", "")
            if not tid:
                if elements > 1:
                    raise doc.fail("<BehaviorTree> without ID (needed when <root> holds other elements)", el)
                tid = f"BehaviorTree_{sum(1 for t in doc.trees if t.startswith('BehaviorTree_'))}"
            else:
                problem = model_name_problem(tid)
                if problem is not None:
                    raise doc.fail(f"<BehaviorTree ID={tid!r}>: {problem}", el)
                if tid in doc.registry:
                    raise doc.fail(f"<BehaviorTree ID={tid!r}>: the ID must not be the name of a registered node", el)
            if tid in doc.trees:
                raise doc.fail(f"BehaviorTree {tid!r} defined twice", el)
            if len(el.children) != 1:
                raise doc.fail(f"BehaviorTree {tid!r} must have exactly one root node, has {len(el.children)}", el)
            doc.trees[tid] = el
        elif el.tag == "TreeNodesModel":
            _check_model(doc, el)
        elif el.tag != "include":
            _warn(doc, f"{source}:{el.line}: element <{el.tag}> in <root> ignored", stacklevel=4)


def _check_model(doc: _Doc, model: _El) -> None:
    """BT.CPP reads the SubTree port declarations of a TreeNodesModel and refuses bad port names."""
    for sub in model.children:
        if sub.tag != "SubTree":
            continue
        sid = sub.attrs.get("ID")
        if not sid:
            raise doc.fail("<SubTree> in <TreeNodesModel> without ID", sub)
        ports = doc.subtree_models.setdefault(sid, {})
        for port in sub.children:
            if port.tag not in ("input_port", "output_port", "inout_port"):
                continue
            name = port.attrs.get("name")
            if name is None:
                raise doc.fail("<SubTree> model port without a name", port)
            if not name or name[0].isdigit():
                raise doc.fail(f"port name {name!r} cannot be empty or start with a digit", port)
            problem = model_name_problem(name)
            if problem is not None and "Root" not in problem:
                raise doc.fail(f"port {problem}", port)
            if name in CONDITION_ATTRIBUTES or name in ("ID", "name", "_autoremap"):
                raise doc.fail(f"port name {name!r} is a reserved attribute name", port)
            ports[name] = port.attrs.get("default")


def _include(doc: _Doc, el: _El, base: Path | None, seen: tuple[str, ...]) -> None:
    path_attr = el.attrs.get("path")
    if not path_attr:
        raise doc.fail("<include> without a path attribute", el)
    if "ros_pkg" in el.attrs and not Path(path_attr).is_absolute():
        raise doc.fail("<include ros_pkg=...> needs ROS package lookup, which this engine does not have", el)
    path = Path(path_attr)
    if not path.is_absolute():
        path = (base or Path.cwd()) / path
    if str(path) in seen:
        raise doc.fail(f"<include path={path_attr!r}> includes itself: {' -> '.join(seen)}", el)
    doc.reusable = False
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise doc.fail(f"<include path={path_attr!r}>: cannot read {path}: {exc.strerror}", el) from None
    _read(doc, text, str(path), path.parent, seen, first=False)


def _resolve(doc: _Doc, el: _El) -> tuple[str, dict[str, str]]:
    attrs = dict(el.attrs)
    tag = el.tag
    if tag in _EXPLICIT:
        tag = attrs.pop("ID", "")
        if not tag:
            raise doc.fail(f"<{el.tag}> without ID", el)
    return tag, attrs


def _is_port_name(name: str) -> bool:
    """BT.CPP's IsAllowedPortName: a letter first and no forbidden character (else a non-port attribute)."""
    return bool(name) and name[0].isalpha() and model_name_problem(name) is None and name not in ("name", "ID")


def split_attributes(attrs: dict[str, str]) -> tuple[dict[str, str], dict[str, str]]:
    """(ports, condition scripts) of an element's attributes, dropping `name` and metadata such as `_uid`."""
    ports, conds = {}, {}
    for key, value in attrs.items():
        if key in CONDITION_ATTRIBUTES:
            conds[key] = value
        elif _is_port_name(key):
            ports[key] = value
    return ports, conds


def _check_scripts(doc: _Doc, el: _El, label: str, tag: str, ports: dict[str, str], conds: dict[str, str]) -> None:
    for key, text in conds.items():
        problem = validate_script(text)
        if problem is not None:
            raise doc.fail(f"{label}: {key}={text!r}: {problem}", el)
    port = _SCRIPT_PORTS.get(tag)
    if port and port in ports and blackboard_key(ports[port]) is None:
        problem = validate_script(ports[port])
        if problem is not None:
            raise doc.fail(f"{label}: {port}={ports[port]!r}: {problem}", el)


def _validate(doc: _Doc, el: _El, stack: tuple[str, ...], prefix: str = "") -> None:
    tag, attrs = _resolve(doc, el)
    if tag == "SubTree":
        _validate_subtree(doc, el, attrs, stack, prefix)
        return
    spec = doc.registry.get(tag)
    if spec is None:
        renamed = _V3_NAMES.get(tag)
        near = (
            [renamed]
            if renamed is not None and renamed in doc.registry
            else difflib.get_close_matches(tag, doc.registry.ids(), n=1)
        )
        hint = f" (did you mean {near[0]!r}?)" if near else ""
        raise doc.fail(f"unknown node <{tag}>{hint}", el)
    name = attrs.pop("name", None)
    label = f"<{tag}>" + (f" {name!r}" if name else "")
    ports, conds = split_attributes(attrs)
    for key, value in ports.items():
        port = spec.port(key)
        if port is None:
            known = ", ".join(p.name for p in spec.ports) or "none"
            raise doc.fail(f"{label}: unknown port {key!r} (ports: {known})", el)
        _check_value(doc, el, label, port, value)
    for port in spec.ports:
        if port.required and port.name not in ports and not spec.btcpp_builtin:
            raise doc.fail(f"{label}: required port {port.name!r} missing", el)
    _check_scripts(doc, el, label, tag, ports, conds)
    n = len(el.children)
    wanted = spec.tick_child_counts
    if wanted is not None and n not in wanted:
        _warn(
            doc,
            f"{el.source}:{el.line}: {label} needs {' or '.join(map(str, wanted))} children, has {n}; "
            "like BT.CPP it loads, and fails when ticked",
            stacklevel=5,
        )
    low, high = spec.min_children, spec.max_children
    if n < low or (high is not None and n > high):
        want = f"exactly {low}" if low == high else f"at least {low}" if high is None else f"{low}..{high}"
        raise doc.fail(f"{label} needs {want} children, has {n}", el)
    if tag == "ReactiveSequence":
        asyncs = [c for c in el.children if _resolve(doc, c)[0] == "AsyncSequence"]
        if len(asyncs) > 1:
            raise doc.fail(f"{label} cannot have more than one async child (AsyncSequence)", el)
    for child in el.children:
        _validate(doc, child, stack, prefix)


def _check_value(doc: _Doc, el: _El, label: str, port: Port, value: str) -> None:
    ref = blackboard_key(value)
    if ref is not None:
        if not ref:
            raise doc.fail(f"{label}: port {port.name!r} has an empty blackboard reference", el)
        return
    if port.direction == OUTPUT:
        raise doc.fail(f"{label}: output port {port.name!r} needs a {{key}} reference, got {value!r}", el)
    try:
        port.convert(value)
    except (TypeError, ValueError):
        raise doc.fail(f"{label}: port {port.name!r}={value!r} is not a valid {port.groot_type}", el) from None


def _validate_subtree(doc: _Doc, el: _El, attrs: dict[str, str], stack: tuple[str, ...], prefix: str) -> None:
    sid = attrs.get("ID")
    if not sid:
        raise doc.fail("<SubTree> without ID", el)
    problem = model_name_problem(sid)
    if problem is not None:
        raise doc.fail(f"<SubTree ID={sid!r}>: {problem}", el)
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
    _, conds = split_attributes(attrs)
    _check_scripts(doc, el, f"<SubTree ID={sid!r}>", "SubTree", {}, conds)
    name = attrs.get("name")
    doc.instances += 1
    path = prefix + (name if name else f"{sid}::#{doc.instances}")
    if path in doc.subtree_paths:
        raise doc.fail(
            f"<SubTree ID={sid!r} name={name!r}>: another SubTree under the same parent has this name "
            "(BT.CPP refuses duplicate subtree paths; rename one or omit the name)",
            el,
        )
    doc.subtree_paths.add(path)
    _validate(doc, doc.trees[sid].children[0], stack + (sid,), path + "/")


def _build(doc: _Doc, el: _El) -> TreeNode:
    tag, attrs = _resolve(doc, el)
    try:
        name = attrs.pop("name", None) or None
        if tag == "SubTree":
            sid = attrs.pop("ID")
            auto = to_bool(attrs.pop("_autoremap", "false"))
            remap, conds = split_attributes(attrs)
            for port, default in doc.subtree_models.get(sid, {}).items():
                if default is not None and port not in remap:
                    remap[port] = default  # the model's default: a literal, or a {key} of the parent
            child = _build(doc, doc.trees[sid].children[0])
            node: TreeNode = SubTree(child, sid, remap=remap, autoremap=auto, name=name)
        else:
            ports, conds = split_attributes(attrs)
            children = [_build(doc, c) for c in el.children]
            node = doc.registry.build(tag, name, ports, children)
        if conds:
            node.set_conditions(conds)
    except (TreeDefinitionError, ScriptError) as exc:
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
    xml: str,
    registry: Registry,
    *,
    source: str = "<string>",
    main_tree: str | None = None,
    base_dir: str | Path | None = None,
) -> tuple[str, TreeNode]:
    """Validate a document and build its main tree's root, unbound (for `TreeSlot.install`)."""
    doc = _document(xml, registry, source, Path(base_dir) if base_dir is not None else None)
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
    base_dir: str | Path | None = None,
) -> Tree:
    """Validate a BTCPP v4 document against `registry`, then build its main tree.

    `<include path=...>` is read relative to `base_dir` (default: the working directory).
    """
    tid, root = load_root(xml, registry, source=source, main_tree=main_tree, base_dir=base_dir)
    try:
        return Tree(
            root,
            tree_id=tid,
            blackboard=blackboard,
            context=context,
            clock=clock,
            enums=registry.enums,
            registry=registry,
        )
    except TreeDefinitionError as exc:
        raise TreeXmlError(str(exc), source=source, line=root.line) from None


def load_tree_file(path: str | Path, registry: Registry, **kwargs: Any) -> Tree:
    """`load_tree` on a file; errors name the file, includes are read relative to it."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise TreeXmlError(f"cannot read: {exc.strerror}", source=str(p)) from None
    kwargs.setdefault("base_dir", p.parent)
    return load_tree(text, registry, source=str(p), **kwargs)


__all__ = [
    "NodeSpec",
    "TreeXmlWarning",
    "escape_bare_ampersands",
    "load_root",
    "load_tree",
    "load_tree_file",
    "save_tree",
    "split_attributes",
    "tree_nodes_model",
]
