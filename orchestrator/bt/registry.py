"""Node-type registry: XML tag -> builder with declared ports, kind and child count.

A Registry starts with the built-in nodes (BTCPP v4 controls and decorators,
Nav2's RecoveryNode, AlwaysSuccess/AlwaysFailure); projects add leaves from a
class or from plain callables. Old BTCPP names stay as aliases. It builds
nodes; it does not parse XML (xml.py) or hold any global state.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass

from orchestrator.bt import controls, decorators, leaves
from orchestrator.bt.core import TreeDefinitionError, TreeNode
from orchestrator.bt.ports import Port, blackboard_key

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
    #: Ports of built-in controls/decorators take literals only, not {key} ...
    literal_ports: bool = False
    #: ... except these count ports, read from the blackboard when the node starts.
    blackboard_ports: frozenset[str] = frozenset()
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
        values = {}
        for key, text in attrs.items():
            port = next((p for p in cls.ports if p.name == key), None)
            if port is None:
                raise TreeDefinitionError(f"{cls.registration_id}: unknown port {key!r}")
            if blackboard_key(text) is not None and key in cls.blackboard_ports:
                values[key] = text
                continue
            if blackboard_key(text) is not None:
                raise TreeDefinitionError(
                    f"{cls.registration_id}: port {key!r} takes a literal, not a blackboard reference {text!r}"
                )
            try:
                values[key] = port.convert(text)
            except (TypeError, ValueError):
                raise TreeDefinitionError(
                    f"{cls.registration_id}: port {key!r}={text!r} is not a valid {port.groot_type}"
                ) from None
        return cls(*children, name=name, **values)

    return build


def _leaf_factory(cls: type[leaves.LeafNode], id: str) -> Factory:
    def build(name: str | None, attrs: Mapping[str, str], children: list[TreeNode]) -> TreeNode:
        return cls(name, ports=attrs, id=id)

    return build


_BUILTIN_COMPOSITES: tuple[type[controls.ControlNode], ...] = (
    controls.Sequence,
    controls.SequenceWithMemory,
    controls.ReactiveSequence,
    controls.Fallback,
    controls.ReactiveFallback,
    controls.Parallel,
    controls.RecoveryNode,
    decorators.Inverter,
    decorators.ForceSuccess,
    decorators.ForceFailure,
    decorators.KeepRunningUntilFailure,
    decorators.RetryUntilSuccessful,
    decorators.Repeat,
    decorators.Timeout,
)
#: Node classes Groot2 knows without a TreeNodesModel entry (RecoveryNode is Nav2's).
BTCPP_BUILTIN_TYPES = frozenset(c for c in _BUILTIN_COMPOSITES if c is not controls.RecoveryNode) | {
    leaves.AlwaysSuccess,
    leaves.AlwaysFailure,
}
# BehaviorTree.CPP v3 spellings still seen in the wild.
_ALIASES = {"SequenceStar": "SequenceWithMemory", "RetryUntilSuccesful": "RetryUntilSuccessful"}


class Registry:
    """Maps node IDs (XML tags) to NodeSpecs."""

    def __init__(self, *, builtins: bool = True) -> None:
        self._specs: dict[str, NodeSpec] = {}
        self._aliases: dict[str, str] = {}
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
                        literal_ports=True,
                        blackboard_ports=cls.blackboard_ports,
                        btcpp_builtin=cls is not controls.RecoveryNode,
                        description=(cls.__doc__ or "").strip().splitlines()[0],
                    )
                )
            for leaf in (leaves.AlwaysSuccess, leaves.AlwaysFailure):
                self.register(leaf, btcpp_builtin=True)
            for old, new in _ALIASES.items():
                self.alias(old, new)

    def _add(self, spec: NodeSpec) -> None:
        if not spec.id or not spec.id.replace("_", "a").isalnum() or spec.id == "SubTree":
            raise TreeDefinitionError(f"invalid node id {spec.id!r}")
        if spec.id in self._specs or spec.id in self._aliases:
            raise TreeDefinitionError(f"node id {spec.id!r} is already registered")
        self._specs[spec.id] = spec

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
