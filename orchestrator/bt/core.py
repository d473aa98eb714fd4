"""Status, transitions, errors and the node base class of the behavior-tree engine.

`TreeNode` owns the public `tick()` / `halt()` templates: it records every
status change as a `Transition`, rejects invalid statuses and wraps any
exception with the node's path. Subclasses override only `_tick` and `_halt`.
Node families live in controls/decorators/leaves; the tree object in tree.py.
"""

from __future__ import annotations

from enum import IntEnum
from typing import TYPE_CHECKING, Any, ClassVar, NamedTuple

from orchestrator.errors import OrchestratorError

if TYPE_CHECKING:
    from orchestrator.bt.ports import Blackboard, Port
    from orchestrator.bt.tree import Tree


class Status(IntEnum):
    """A node's status (BTCPP v4 without SKIPPED: we have no pre-condition scripts)."""

    IDLE = 0
    RUNNING = 1
    SUCCESS = 2
    FAILURE = 3


IDLE, RUNNING, SUCCESS, FAILURE = Status.IDLE, Status.RUNNING, Status.SUCCESS, Status.FAILURE


class Transition(NamedTuple):
    """One status change of one node: (path, before, after), statuses as names."""

    path: str
    before: str
    after: str


class TreeError(OrchestratorError):
    """A behavior tree could not be defined, loaded or ticked."""


class TreeDefinitionError(TreeError):
    """A tree built in Python is malformed (wrong child count, unknown or bad port)."""


class TreeXmlError(TreeError):
    """A BTCPP XML document is malformed or does not match the registry."""

    def __init__(self, message: str, *, source: str = "<string>", line: int | None = None) -> None:
        self.source = source
        self.line = line
        where = f"{source}:{line}" if line is not None else source
        super().__init__(f"{where}: {message}")


class TreeExecutionError(TreeError):
    """A node raised or misbehaved while ticked or halted; `path` says which."""

    def __init__(self, path: str, message: str) -> None:
        self.path = path
        super().__init__(f"{path}: {message}")


class _UnboundLog:
    """Stands in for a tree's log until the node is part of a Tree."""

    def append(self, transition: Transition) -> None:
        raise TreeDefinitionError("a node can only be ticked or halted inside a Tree")


_UNBOUND_LOG: Any = _UnboundLog()
_UNBOUND_TRANS = [[Transition("<unbound>", a.name, b.name) for b in Status] for a in Status]


class TreeNode:
    """Base of every node: status, children, path and the tick/halt templates.

    A node whose status is not RUNNING starts afresh when ticked (except
    SequenceWithMemory after a failure, as in BTCPP); nodes reset their own
    memory when they complete or are halted. `halt()` of a
    non-IDLE node halts its subtree (children first, in order), then records
    its own change to IDLE; an IDLE node ignores it, so on_halted runs once.
    """

    __slots__ = (
        "_log",
        "_trans",
        "blackboard",
        "children",
        "id",
        "line",
        "name",
        "path",
        "status",
        "tree",
    )

    #: "Action", "Condition", "Control", "Decorator" or "SubTree" (Groot2's categories).
    kind: ClassVar[str] = "Action"
    #: Tag in BTCPP XML; an instance may carry another (leaves registered by name).
    registration_id: ClassVar[str] = ""
    #: Declared ports of the node type.
    ports: ClassVar[tuple[Port, ...]] = ()

    def __init__(self, name: str | None = None, *, id: str | None = None) -> None:
        self.id = id or self.registration_id or type(self).__name__
        self.name = name or self.id
        self.status = IDLE
        self.children: tuple[TreeNode, ...] = ()
        self.path = self.name
        self.tree: Tree | None = None
        self.blackboard: Blackboard | None = None
        self.line: int | None = None
        self._log: list[Transition] = _UNBOUND_LOG
        self._trans: list[list[Transition]] = _UNBOUND_TRANS

    # -- templates ---------------------------------------------------------
    def tick(self) -> Status:
        """Tick the node once; returns RUNNING, SUCCESS or FAILURE."""
        before = self.status
        try:
            after = self._tick()
        except TreeError:
            raise
        except Exception as exc:
            raise TreeExecutionError(self.path, f"{type(exc).__name__}: {exc}") from exc
        if after is not before:
            if after.__class__ is not Status or after is IDLE:
                raise TreeExecutionError(self.path, f"tick returned {after!r}, not RUNNING/SUCCESS/FAILURE")
            self.status = after
            self._log.append(self._trans[before][after])
        elif after is IDLE:
            raise TreeExecutionError(self.path, "tick returned IDLE")
        return after

    def halt(self) -> None:
        """Stop the node (on_halted on RUNNING leaves below), reset it to IDLE."""
        before = self.status
        if before is IDLE:
            return
        try:
            self._halt()
        except TreeError:
            raise
        except Exception as exc:
            raise TreeExecutionError(self.path, f"halt: {type(exc).__name__}: {exc}") from exc
        self.status = IDLE
        self._log.append(self._trans[before][IDLE])

    # -- hooks -------------------------------------------------------------
    def _tick(self) -> Status:
        raise NotImplementedError(f"{type(self).__name__} does not implement _tick")

    def _halt(self) -> None:
        """Halt children and reset memory; leaves call on_halted if RUNNING."""
        for child in self.children:
            if child.status is not IDLE:
                child.halt()

    def _reset_children(self) -> None:
        for child in self.children:
            if child.status is not IDLE:
                child.halt()

    # -- description -------------------------------------------------------
    def attributes(self) -> dict[str, str]:
        """The XML attributes (ports, in declaration order) this node was given, without `name`."""
        return {}

    def _bind(self, tree: Tree, path: str, blackboard: Blackboard, log: list[Transition]) -> None:
        self.tree = tree
        self.path = path
        self.blackboard = blackboard
        self._log = log
        names = [s.name for s in Status]
        self._trans = [[Transition(path, a, b) for b in names] for a in names]

    def _unbind(self) -> None:
        self.tree = None
        self.blackboard = None
        self._log = _UNBOUND_LOG
        self._trans = _UNBOUND_TRANS

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.path} {self.status.name}>"


def check_children(node: TreeNode, children: tuple[Any, ...], low: int, high: int | None) -> None:
    """Raise TreeDefinitionError unless low <= len(children) <= high and all are nodes."""
    for child in children:
        if not isinstance(child, TreeNode):
            raise TreeDefinitionError(f"{node.id} {node.name!r}: child {child!r} is not a TreeNode")
    n = len(children)
    if n < low or (high is not None and n > high):
        want = f"exactly {low}" if low == high else f"at least {low}" if high is None else f"{low}..{high}"
        raise TreeDefinitionError(f"{node.id} {node.name!r} needs {want} children, has {n}")
