"""Node-type registry: XML tag -> builder with declared ports, kind and child count.

A Registry starts with BehaviorTree.CPP 4.10's built-in nodes (its whole
`BehaviorTreeFactory` list) and Nav2's RecoveryNode; projects add leaves from
a class or from plain callables, and scripting enums. Like BT.CPP it refuses
the v3 names (SequenceStar, RetryUntilSuccesful). It builds nodes; it does
not parse XML (xml.py) or hold any global state.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from enum import Enum

from orchestrator.bt import blackboard_nodes, branching, controls, decorators, leaves, parallel, timing
from orchestrator.bt.core import TreeDefinitionError, TreeNode
from orchestrator.bt.ports import Port

Factory = Callable[[str | None, Mapping[str, str], list[TreeNode]], TreeNode]


@dataclass(frozen=True, slots=True)
class NodeSpec:
    """What the registry knows of one node type."""

    id: str
    kind: str  # Action, Condition, Control, Decorator
    ports: tuple[Port, ...]
    factory: Factory
    min_children: int = 0
    max_children: int | None = 0
    #: Child counts BT.CPP accepts only when ticking (IfThenElse, WhileDoElse); loading just warns.
    tick_child_counts: tuple[int, ...] | None = None
    #: Known to Groot2 without a TreeNodesModel entry (BTCPP's own nodes).
    btcpp_builtin: bool = False
    description: str = ""

    def port(self, name: str) -> Port | None:
        for port in self.ports:
            if port.name == name:
                return port
        return None


def _composite_factory(cls: type[controls.ControlNode]) -> Factory:
    def build(name: str | None, attrs: Mapping[str, str], children: list[TreeNode]) -> TreeNode:
        return cls(*children, name=name, **attrs)

    return build


def _leaf_factory(cls: type[leaves.LeafNode], id: str) -> Factory:
    def build(name: str | None, attrs: Mapping[str, str], children: list[TreeNode]) -> TreeNode:
        return cls(name, ports=attrs, id=id)

    return build


#: BT.CPP 4.10's built-in controls and decorators (bt_factory.cpp), then Nav2's RecoveryNode.
_BUILTIN_COMPOSITES: tuple[type[controls.ControlNode], ...] = (
    controls.Fallback,
    controls.AsyncFallback,
    controls.Sequence,
    controls.AsyncSequence,
    controls.SequenceWithMemory,
    parallel.Parallel,
    parallel.ParallelAll,
    controls.ReactiveSequence,
    controls.ReactiveFallback,
    branching.IfThenElse,
    branching.WhileDoElse,
    branching.TryCatch,
    decorators.Inverter,
    decorators.RetryUntilSuccessful,
    decorators.KeepRunningUntilFailure,
    decorators.Repeat,
    timing.Timeout,
    timing.Delay,
    decorators.RunOnce,
    decorators.ForceSuccess,
    decorators.ForceFailure,
    blackboard_nodes.Precondition,
    branching.Switch2,
    branching.Switch3,
    branching.Switch4,
    branching.Switch5,
    branching.Switch6,
    blackboard_nodes.LoopInt,
    blackboard_nodes.LoopBool,
    blackboard_nodes.LoopDouble,
    blackboard_nodes.LoopString,
    blackboard_nodes.SkipUnlessUpdated,
    blackboard_nodes.WaitValueUpdate,
    controls.RecoveryNode,
)
#: BT.CPP 4.10's built-in leaves.
_BUILTIN_LEAVES: tuple[type[leaves.LeafNode], ...] = (
    leaves.AlwaysSuccess,
    leaves.AlwaysFailure,
    blackboard_nodes.ScriptNode,
    blackboard_nodes.ScriptCondition,
    blackboard_nodes.SetBlackboard,
    timing.Sleep,
    blackboard_nodes.UnsetBlackboard,
    blackboard_nodes.WasEntryUpdated,
)
#: Node classes Groot2 knows without a TreeNodesModel entry (RecoveryNode is Nav2's).
BTCPP_BUILTIN_TYPES = frozenset(c for c in _BUILTIN_COMPOSITES if c is not controls.RecoveryNode) | frozenset(
    _BUILTIN_LEAVES
)
#: Characters BT.CPP forbids in model names (`findForbiddenChar`), besides control characters.
_FORBIDDEN = frozenset(" \t\n\r<>&\"'/\\:*?|.")


def model_name_problem(name: str) -> str | None:
    """Why BT.CPP would refuse `name` as a node type or tree ID, or None."""
    if not name:
        return "a node type name cannot be empty"
    if name in ("Root", "root"):
        return "'Root' is a reserved name and cannot be used as a node type"
    for c in name:
        if c in _FORBIDDEN or ord(c) < 32 or ord(c) == 127:
            return f"name {name!r} contains the forbidden character {c!r}"
    return None


class Registry:
    """Maps node IDs (XML tags) to NodeSpecs."""

    def __init__(self, *, builtins: bool = True) -> None:
        self._specs: dict[str, NodeSpec] = {}
        self._aliases: dict[str, str] = {}
        self._enums: dict[str, int] = {}
        #: Bumped by every registration: a document validated against this registry stays valid while it holds.
        self.revision = 0
        if builtins:
            for cls in _BUILTIN_COMPOSITES:
                self._add(
                    NodeSpec(
                        cls.registration_id,
                        cls.kind,
                        cls.ports,
                        _composite_factory(cls),
                        cls.min_children,
                        cls.max_children,
                        tick_child_counts=cls.required_children,
                        btcpp_builtin=cls is not controls.RecoveryNode,
                        description=(cls.__doc__ or "").strip().splitlines()[0],
                    )
                )
            for leaf in _BUILTIN_LEAVES:
                self.register(leaf, btcpp_builtin=True)

    @property
    def enums(self) -> dict[str, int]:
        """Scripting enums (name -> integer) registered so far."""
        return dict(self._enums)

    def register_enum(self, name: str, value: int) -> None:
        """Let scripts and Switch cases name `value` as `name` (BT.CPP's registerScriptingEnum)."""
        if not name.isidentifier():
            raise TreeDefinitionError(f"enum name {name!r} is not an identifier")
        if isinstance(value, bool) or not isinstance(value, int):
            raise TreeDefinitionError(f"enum {name!r}: value {value!r} is not an integer")
        self._enums[name] = value
        self.revision += 1

    def register_enums(self, values: Mapping[str, int] | type[Enum]) -> None:
        """Register several enums: a mapping, or an Enum class (its members' names and int values)."""
        if isinstance(values, Mapping):
            for name, value in values.items():
                self.register_enum(name, value)
            return
        for member in values:
            self.register_enum(member.name, int(member.value))

    def _add(self, spec: NodeSpec) -> None:
        problem = model_name_problem(spec.id)
        if problem is not None or spec.id == "SubTree":
            raise TreeDefinitionError(f"invalid node id {spec.id!r}: {problem or 'reserved for subtrees'}")
        if spec.id in self._specs or spec.id in self._aliases:
            raise TreeDefinitionError(f"node id {spec.id!r} is already registered")
        self._specs[spec.id] = spec
        self.revision += 1

    def register(
        self, cls: type[leaves.LeafNode], id: str | None = None, *, btcpp_builtin: bool = False, description: str = ""
    ) -> NodeSpec:
        """Register a Condition or StatefulAction subclass (ports from its `ports` attribute).

        The class must accept `cls(name, ports=..., id=...)` like LeafNode does.
        """
        if not (isinstance(cls, type) and issubclass(cls, leaves.LeafNode)):
            raise TreeDefinitionError(f"{cls!r} is not a Condition or StatefulAction class")
        node_id = id or cls.registration_id or cls.__name__
        spec = NodeSpec(
            node_id,
            cls.kind,
            tuple(cls.ports),
            _leaf_factory(cls, node_id),
            btcpp_builtin=btcpp_builtin,
            description=description or (cls.__doc__ or "").strip().split("\n")[0],
        )
        self._add(spec)
        return spec

    def register_control(
        self, cls: type[controls.ControlNode], id: str | None = None, *, description: str = ""
    ) -> NodeSpec:
        """Register a project's own control or decorator class (built as `cls(*children, name=..., **ports)`)."""
        if not (isinstance(cls, type) and issubclass(cls, controls.ControlNode)):
            raise TreeDefinitionError(f"{cls!r} is not a ControlNode class")
        node_id = id or cls.registration_id or cls.__name__
        spec = NodeSpec(
            node_id,
            cls.kind,
            tuple(cls.ports),
            _composite_factory(cls),
            cls.min_children,
            cls.max_children,
            description=description or (cls.__doc__ or "").strip().split("\n")[0],
        )
        self._add(spec)
        return spec

    def register_action(
        self,
        id: str,
        on_start: Callable,
        on_running: Callable | None = None,
        on_halted: Callable | None = None,
        *,
        ports: Iterable[Port] = (),
        description: str = "",
    ) -> NodeSpec:
        """Register a StatefulAction made of callables, each called with the node.

        `on_start(node)` and `on_running(node)` return a Status; `on_halted(node)`
        returns nothing. The node gives `get_input`, `set_output`, `context`, `now()`.
        """
        declared = tuple(ports)

        def build(name: str | None, attrs: Mapping[str, str], children: list[TreeNode]) -> TreeNode:
            return leaves.FunctionAction(id, on_start, on_running, on_halted, declared=declared, name=name, ports=attrs)

        spec = NodeSpec(id, "Action", declared, build, description=description)
        self._add(spec)
        return spec

    def register_condition(
        self, id: str, check: Callable, *, ports: Iterable[Port] = (), description: str = ""
    ) -> NodeSpec:
        """Register a Condition whose `check(node)` returns a bool."""
        declared = tuple(ports)

        def build(name: str | None, attrs: Mapping[str, str], children: list[TreeNode]) -> TreeNode:
            return leaves.FunctionCondition(id, check, declared=declared, name=name, ports=attrs)

        spec = NodeSpec(id, "Condition", declared, build, description=description)
        self._add(spec)
        return spec

    def alias(self, old: str, new: str) -> None:
        """Let `old` name the node type registered as `new`."""
        if new not in self._specs:
            raise TreeDefinitionError(f"alias {old!r}: {new!r} is not registered")
        if old in self._specs:
            raise TreeDefinitionError(f"alias {old!r} is already a node id")
        self._aliases[old] = new
        self.revision += 1

    def get(self, id: str) -> NodeSpec | None:
        """The spec registered under `id` or one of its aliases, or None."""
        return self._specs.get(self._aliases.get(id, id))

    def __getitem__(self, id: str) -> NodeSpec:
        spec = self.get(id)
        if spec is None:
            raise KeyError(f"node type {id!r} is not registered")
        return spec

    def __contains__(self, id: str) -> bool:
        return self.get(id) is not None

    def ids(self) -> list[str]:
        """Registered ids (no aliases), in registration order."""
        return list(self._specs)

    def build(
        self,
        id: str,
        name: str | None = None,
        attrs: Mapping[str, str] | None = None,
        children: Iterable[TreeNode] = (),
    ) -> TreeNode:
        """Build one node from its id, instance name, raw port strings and children."""
        spec = self[id]
        return spec.factory(name, dict(attrs or {}), list(children))
