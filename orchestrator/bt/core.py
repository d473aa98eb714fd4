"""Status, transitions and the node base class of the behavior-tree engine (errors re-exported from errors.py).

`TreeNode` owns the public `tick()` / `halt()` templates: it records every
status change as a `Transition`, runs the node's pre/post-condition scripts
(BT.CPP's `_skipIf` ... `_post`), rejects invalid statuses and wraps any
exception with the node's path. Subclasses override only the hooks `_tick`,
`_halt` and, for snapshots, `_memory` / `_restore_memory`.
Ports are read through port_values.py; node families live in
controls/decorators/leaves; the tree object in tree.py.
"""

from __future__ import annotations

from enum import IntEnum
from typing import TYPE_CHECKING, Any, ClassVar, NamedTuple

from orchestrator.bt.errors import TreeDefinitionError, TreeError, TreeExecutionError, TreeXmlError
from orchestrator.bt.port_values import PortValues

if TYPE_CHECKING:
    from orchestrator.bt.ports import Blackboard, Port
    from orchestrator.bt.tree import Tree


class Status(IntEnum):
    """A node's status, numbered as BT.CPP's NodeStatus.

    SKIPPED is only ever returned to the parent (a pre-condition skipped the
    node, or all its children were skipped); a node never keeps it as its status.
    """

    IDLE = 0
    RUNNING = 1
    SUCCESS = 2
    FAILURE = 3
    SKIPPED = 4


IDLE, RUNNING, SUCCESS, FAILURE, SKIPPED = (
    Status.IDLE,
    Status.RUNNING,
    Status.SUCCESS,
    Status.FAILURE,
    Status.SKIPPED,
)


class Transition(NamedTuple):
    """One status change of one node: (path, before, after), statuses as names."""

    path: str
    before: str
    after: str


class _UnboundLog:
    """Stands in for a tree's log until the node is part of a Tree."""

    def append(self, transition: Transition) -> None:
        raise TreeDefinitionError("a node can only be ticked or halted inside a Tree")


_UNBOUND_LOG: Any = _UnboundLog()
_UNBOUND_TRANS = [[Transition("<unbound>", a.name, b.name) for b in Status] for a in Status]

#: BT.CPP's pre-condition attributes, in the order it checks them, and its post-conditions.
PRE_CONDITIONS = ("_failureIf", "_successIf", "_skipIf", "_while")
POST_CONDITIONS = ("_onHalted", "_onFailure", "_onSuccess", "_post")
CONDITION_ATTRIBUTES = PRE_CONDITIONS + POST_CONDITIONS


class _Conditions:
    """A node's compiled pre/post-condition scripts (absent on most nodes)."""

    __slots__ = ("env", "post", "pre", "texts", "while_")

    def __init__(self, texts: dict[str, str]) -> None:
        from orchestrator.bt.scripting import Script

        self.texts = dict(texts)
        self.pre = [(a, Script(texts[a])) for a in PRE_CONDITIONS[:3] if a in texts]
        self.while_ = Script(texts["_while"]) if "_while" in texts else None
        self.post = {a: Script(texts[a]) for a in POST_CONDITIONS if a in texts}
        self.env: Any = None


class TreeNode(PortValues):
    """Base of every node: status, children, ports, path and the tick/halt templates.

    A node whose status is not RUNNING starts afresh when ticked (except
    SequenceWithMemory after a failure, as in BTCPP); nodes reset their own
    memory when they complete or are halted. `halt()` of a
    non-IDLE node halts its subtree (children first, in order), then records
    its own change to IDLE; an IDLE node ignores it, so on_halted runs once.
    Pre-conditions are checked when the node is not RUNNING (`_while` also
    while it runs), post-conditions when it completes or is halted, as BT.CPP's
    `executeTick` does; a SKIPPED node is left IDLE.
    """

    __slots__ = (
        "_conds",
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
    #: Nodes with a timer (Sleep, Delay, Timeout) have `timer` and `_fire()`; the tree fires them when due.
    has_timer: ClassVar[bool] = False

    def __init__(self, name: str | None = None, *, id: str | None = None) -> None:
        self.id = id or self.registration_id or type(self).__name__
        self.name = name or self.id
        self.status = IDLE
        self.children: tuple[TreeNode, ...] = ()
        self.path = self.name
        self.tree: Tree | None = None
        self.blackboard: Blackboard | None = None
        self.line: int | None = None
        self._conds: _Conditions | None = None
        self._decl: dict[str, Port] = {}
        self._given: dict[str, str] = {}
        self._inputs: dict[str, tuple[int, Any, Port]] = {}
        self._outputs: dict[str, str] = {}
        self._log: list[Transition] = _UNBOUND_LOG
        self._trans: list[list[Transition]] = _UNBOUND_TRANS

    # -- templates ---------------------------------------------------------
    def tick(self) -> Status:
        """Tick the node once; returns RUNNING, SUCCESS, FAILURE or SKIPPED."""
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
            if after is SKIPPED:
                self._leave_skipped()
                return SKIPPED
            self.status = after
            self._log.append(self._trans[before][after])
        elif after is IDLE:
            raise TreeExecutionError(self.path, "tick returned IDLE")
        return after

    def _tick_with_conditions(self) -> Status:
        conds = self._conds
        assert conds is not None
        before = self.status
        after: Any = None
        try:
            if before is not RUNNING:
                for attr, script in conds.pre:
                    if self._truth(script):
                        after = FAILURE if attr == "_failureIf" else SUCCESS if attr == "_successIf" else SKIPPED
                        break
                if after is None and conds.while_ is not None and not self._truth(conds.while_):
                    after = SKIPPED
            elif conds.while_ is not None and not self._truth(conds.while_):
                self.halt()
                return SKIPPED
            if after is None:
                after = self._tick()
            if after is SUCCESS or after is FAILURE:
                self._run_post("_onSuccess" if after is SUCCESS else "_onFailure")
                self._run_post("_post")
        except TreeError:
            raise
        except Exception as exc:
            raise TreeExecutionError(self.path, f"{type(exc).__name__}: {exc}") from exc
        if after.__class__ is not Status or after is IDLE:
            raise TreeExecutionError(self.path, f"tick returned {after!r}, not RUNNING/SUCCESS/FAILURE")
        if after is SKIPPED:
            self._leave_skipped()
        elif after is not before:
            self.status = after
            self._log.append(self._trans[before][after])
        return after

    def _leave_skipped(self) -> None:
        """A skipped node is left IDLE (BT.CPP never stores SKIPPED): halt a running one, reset a completed one."""
        if self.status is RUNNING:
            self.halt()
        elif self.status is not IDLE:
            before = self.status
            self.status = IDLE
            self._log.append(self._trans[before][IDLE])

    def _truth(self, script: Any) -> bool:
        from orchestrator.bt.scripting import to_bool

        return to_bool(self._run_script(script))

    def _run_script(self, script: Any) -> Any:
        """Run a parsed Script against this node's blackboard; counts its writes on the tree."""
        env = self._script_env()
        try:
            return script.run(env)
        finally:
            if env.writes:
                self.tree.writes += env.writes  # type: ignore[union-attr]
                env.writes = 0

    def _script_env(self) -> Any:
        from orchestrator.bt.scripting import ScriptEnv

        conds = self._conds
        env = conds.env if conds is not None else None
        if env is None or env.blackboard is not self.blackboard:
            env = ScriptEnv(self.blackboard, self.tree.enums if self.tree is not None else None)
            if conds is not None:
                conds.env = env
        return env

    def _run_post(self, attr: str) -> None:
        conds = self._conds
        if conds is not None:
            script = conds.post.get(attr)
            if script is not None:
                self._run_script(script)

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

    def _halt_with_conditions(self) -> None:
        """`halt` of a node with scripts: `_onHalted` runs after a RUNNING node's halt."""
        before = self.status
        if before is IDLE:
            return
        try:
            self._halt()
            if before is RUNNING:
                self._run_post("_onHalted")
        except TreeError:
            raise
        except Exception as exc:
            raise TreeExecutionError(self.path, f"halt: {type(exc).__name__}: {exc}") from exc
        self.status = IDLE
        self._log.append(self._trans[before][IDLE])

    def set_conditions(self, scripts: dict[str, str]) -> None:
        """Attach pre/post-condition scripts (`_skipIf` ...: script text); ScriptError if one does not parse.

        The node then ticks and halts through the templates that run them: its
        class becomes a subclass whose `tick`/`halt` are `_tick_with_conditions`
        / `_halt_with_conditions`, so nodes without scripts pay nothing for them.
        """
        unknown = sorted(set(scripts) - set(CONDITION_ATTRIBUTES))
        if unknown:
            raise TreeDefinitionError(f"{self.id} {self.name!r}: unknown condition attribute {unknown[0]!r}")
        self._conds = _Conditions(scripts) if scripts else None
        plain = node_class(self)
        self.__class__ = _scripted_class(plain) if scripts else plain

    @property
    def conditions(self) -> dict[str, str]:
        """The node's pre/post-condition scripts as written (attribute -> text)."""
        return dict(self._conds.texts) if self._conds is not None else {}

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

    def _wake_up(self) -> None:
        """Ask the tree to tick again at once (BT.CPP's emitWakeUpSignal, as `tickOnce` honours it)."""
        if self.tree is not None:
            self.tree.woken = True

    def _memory(self) -> dict[str, Any]:
        """The node's internal memory as JSON-serialisable values (for Tree.snapshot); none by default."""
        return {}

    def _restore_memory(self, memory: dict[str, Any]) -> None:
        """Set the memory `_memory` returned; a node without memory takes none."""
        if memory:
            raise TreeExecutionError(self.path, f"{type(self).__name__} keeps no memory, got {sorted(memory)}")

    # -- description -------------------------------------------------------
    def attributes(self) -> dict[str, str]:
        """The XML attributes (ports as given, then condition scripts) this node was given, without `name`."""
        out = dict(self._given)
        if self._conds is not None:
            out.update(self._conds.texts)
        return out

    def _bind(self, tree: Tree, path: str, blackboard: Blackboard, log: list[Transition]) -> None:
        self.tree = tree
        self.path = path
        self.blackboard = blackboard
        self._log = log
        self._trans = _transitions(path)

    def _unbind(self) -> None:
        self.tree = None
        self.blackboard = None
        self._log = _UNBOUND_LOG
        self._trans = _UNBOUND_TRANS

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.path} {self.status.name}>"


#: Each path's table of transitions (before -> after), shared by every node bound at that path: a mission's
#: trees are built again at each start and plan, with the same paths.
_TRANSITION_TABLES: dict[str, list[list[Transition]]] = {}
_TRANSITION_TABLES_KEPT = 65536


def _transitions(path: str) -> list[list[Transition]]:
    table = _TRANSITION_TABLES.get(path)
    if table is None:
        if len(_TRANSITION_TABLES) >= _TRANSITION_TABLES_KEPT:
            _TRANSITION_TABLES.clear()
        names = [s.name for s in Status]
        table = _TRANSITION_TABLES[path] = [[Transition(path, a, b) for b in names] for a in names]
    return table


_SCRIPTED: dict[type, type] = {}


def _scripted_class(cls: type) -> type:
    """`cls` with the tick/halt templates that run condition scripts (same slots, so an instance may switch)."""
    sub = _SCRIPTED.get(cls)
    if sub is None:
        sub = type(
            cls.__name__,
            (cls,),
            {
                "__slots__": (),
                "__module__": cls.__module__,
                "__doc__": cls.__doc__,
                "tick": TreeNode._tick_with_conditions,
                "halt": TreeNode._halt_with_conditions,
                "plain_class": cls,
            },
        )
        _SCRIPTED[cls] = sub
    return sub


def node_class(node: TreeNode) -> type:
    """The node's own class, also when scripts gave it the scripted subclass."""
    cls = type(node)
    return cls.__dict__.get("plain_class", cls)


def check_children(node: TreeNode, children: tuple[Any, ...], low: int, high: int | None) -> None:
    """Raise TreeDefinitionError unless low <= len(children) <= high and all are nodes."""
    for child in children:
        if not isinstance(child, TreeNode):
            raise TreeDefinitionError(f"{node.id} {node.name!r}: child {child!r} is not a TreeNode")
    n = len(children)
    if n < low or (high is not None and n > high):
        want = f"exactly {low}" if low == high else f"at least {low}" if high is None else f"{low}..{high}"
        raise TreeDefinitionError(f"{node.id} {node.name!r} needs {want} children, has {n}")


__all__ = [
    "CONDITION_ATTRIBUTES",
    "FAILURE",
    "IDLE",
    "POST_CONDITIONS",
    "PRE_CONDITIONS",
    "RUNNING",
    "SKIPPED",
    "SUCCESS",
    "Status",
    "Transition",
    "TreeDefinitionError",
    "TreeError",
    "TreeExecutionError",
    "TreeNode",
    "TreeXmlError",
    "check_children",
    "node_class",
]
