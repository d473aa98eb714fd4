"""The Tree: a root node bound to its blackboard, context, clock and transition log.

Node paths: `<tree id>/<segment>/<segment>/...`, one segment a node from the
root down; a segment is the node's `name` (default: its XML tag, or the ID of
a SubTree), suffixed `[k]` (1-based, in child order) when siblings share it,
e.g. `PlanManagerTree/ReactiveSequence/Sequence/move_base[2]`.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Iterator, Mapping
from typing import Any

from orchestrator.bt.core import (
    FAILURE,
    RUNNING,
    SKIPPED,
    SUCCESS,
    Status,
    Transition,
    TreeDefinitionError,
    TreeExecutionError,
    TreeNode,
    check_children,
)
from orchestrator.bt.leaves import LeafNode
from orchestrator.bt.ports import Blackboard, blackboard_key

#: Re-ticks one Tree.tick() grants to nodes that wake the tree (see Tree.tick).
MAX_WAKE_UPS = 64


class SubTree(TreeNode):
    """Runs another BehaviorTree under its own blackboard.

    Returns its child's status (the child is reset when it completes); halt
    halts the child. `remap` maps the subtree's keys to the parent's
    (`{key}` values) or sets them to literals; `autoremap` shares every key.
    """

    __slots__ = ("autoremap", "remap", "subtree_id")
    kind = "SubTree"
    registration_id = "SubTree"

    def __init__(
        self,
        child: TreeNode,
        subtree_id: str,
        *,
        remap: Mapping[str, str] | None = None,
        autoremap: bool = False,
        name: str | None = None,
    ) -> None:
        super().__init__(name or subtree_id)
        check_children(self, (child,), 1, 1)
        self.children = (child,)
        self.subtree_id = subtree_id
        self.remap = dict(remap or {})
        self.autoremap = autoremap

    def _tick(self) -> Status:
        child = self.children[0]
        st = child.tick()
        if st is SUCCESS or st is FAILURE:
            child.halt()
        return st

    def attributes(self) -> dict[str, str]:
        out = {"ID": self.subtree_id}
        out.update(self.remap)
        if self.autoremap:
            out["_autoremap"] = "true"
        out.update(self.conditions)
        return out

    def make_blackboard(self, parent: Blackboard) -> Blackboard:
        """A fresh blackboard for this instance, remapped onto `parent`."""
        links, literals = {}, {}
        for key, value in self.remap.items():
            ref = blackboard_key(value)
            if ref is None:
                literals[key] = value
            else:
                links[key] = key if ref == "=" else ref
        return Blackboard(literals, parent=parent, remap=links, autoremap=self.autoremap)


class TreeSlot(LeafNode):
    """Runs a tree installed at runtime (e.g. the dispatched plan); a leaf in XML.

    Returns the installed root's status (the root is reset when it
    completes); FAILURE when nothing is installed. Halt halts the installed
    tree. `install()` first halts and removes the previous one; its nodes'
    paths continue the slot's: `<slot path>/<root segment>/...`.
    """

    __slots__ = ()
    registration_id = "TreeSlot"

    def _tick(self) -> Status:
        if not self.children:
            return FAILURE
        root = self.children[0]
        st = root.tick()
        if st is SKIPPED:
            return FAILURE  # an installed tree that skips itself did not run the plan
        if st is not RUNNING:
            root.halt()
        return st

    @property
    def installed(self) -> TreeNode | None:
        return self.children[0] if self.children else None

    def install(self, root: TreeNode, *, blackboard: Blackboard | None = None) -> None:
        """Replace the installed tree by `root` (unbound), with its own blackboard by default."""
        if self.tree is None:
            raise TreeExecutionError(self.path, "a TreeSlot must be in a Tree before installing")
        self.clear()
        self.tree._attach(self, root, blackboard if blackboard is not None else Blackboard())

    def clear(self) -> None:
        """Halt and remove the installed tree, if any (its transitions go to the tree's log)."""
        if self.children:
            old = self.children[0]
            old.halt()
            self.tree._detach(old)  # type: ignore[union-attr]
            self.children = ()


class Tree:
    """A behavior tree ready to tick.

    `tick()` ticks the root once and returns the transitions since the last
    tick()/halt() returned (those of this tick, plus any a TreeSlot install
    caused in between), in the order they happened; empty when nothing
    changed. `halt()` halts every RUNNING node once; returns the same way.
    """

    def __init__(
        self,
        root: TreeNode,
        *,
        tree_id: str = "MainTree",
        blackboard: Blackboard | None = None,
        context: Any = None,
        clock: Callable[[], float] | None = None,
        enums: Mapping[str, int] | None = None,
        registry: Any = None,
    ) -> None:
        if "/" in tree_id:
            raise TreeDefinitionError(f"tree id {tree_id!r} must not contain '/'")
        self.root = root
        self.tree_id = tree_id
        self.blackboard = blackboard if blackboard is not None else Blackboard()
        self.context = context
        self.clock = clock
        #: Scripting enums (name -> int) the tree's scripts and Switch nodes read.
        self.enums: dict[str, int] = dict(enums or {})
        #: The Registry the tree was loaded with (restore rebuilds a TreeSlot's content with it).
        self.registry = registry
        #: Set by a node that asks to be ticked again at once (BT.CPP's wake-up signal).
        self.woken = False
        #: What the root returned at the last tick (SKIPPED included, which `status` never is).
        self.last_status = Status.IDLE
        self.tick_count = 0
        #: Blackboard entries its nodes wrote (set_output), for a replay that skips settled ticks.
        self.writes = 0
        self._log: list[Transition] = []
        self._nodes: dict[str, TreeNode] = {}
        self._timers: list[Any] = []
        self._bind(root, f"{tree_id}/{self._segment(root)}", self.blackboard)

    @staticmethod
    def _segment(node: TreeNode) -> str:
        # BT.CPP allows "/" in instance names; our paths use it as the separator, so it is written %2F.
        return node.name.replace("/", "%2F") if "/" in node.name else node.name

    def _bind(self, node: TreeNode, path: str, blackboard: Blackboard) -> None:
        if node.tree is not None and node.tree is not self:
            raise TreeDefinitionError(f"{path}: node already belongs to another tree")
        if node.tree is self:
            raise TreeDefinitionError(f"{path}: node {node.name!r} appears twice in the tree")
        if path in self._nodes:
            raise TreeDefinitionError(f"{path}: two nodes have this path; rename one")
        node._bind(self, path, blackboard, self._log)
        self._nodes[path] = node
        if node.has_timer:
            self._timers.append(node)
        for how, key, _ in node._inputs.values():
            if how == 1 and key:  # a {key} port: the entry exists from now on, as in BT.CPP
                blackboard.declare(key)
        for key in node._outputs.values():
            blackboard.declare(key)
        if isinstance(node, SubTree):
            blackboard = node.make_blackboard(blackboard)
        segments = [self._segment(child) for child in node.children]
        counts = Counter(segments)
        seen: Counter[str] = Counter()
        for child, seg in zip(node.children, segments):
            if counts[seg] > 1:
                seen[seg] += 1
                seg = f"{seg}[{seen[seg]}]"
            self._bind(child, f"{path}/{seg}", blackboard)

    @property
    def status(self) -> Status:
        """The root's status after the last tick (IDLE before the first and after halt)."""
        return self.root.status

    def _attach(self, slot: TreeSlot, root: TreeNode, blackboard: Blackboard) -> None:
        slot.children = (root,)
        try:
            self._bind(root, f"{slot.path}/{self._segment(root)}", blackboard)
        except TreeDefinitionError:
            self._detach(root)
            slot.children = ()
            raise

    def _detach(self, node: TreeNode) -> None:
        for child in node.children:
            self._detach(child)
        if node.tree is self:
            self._nodes.pop(node.path, None)
            if node.has_timer:
                self._timers.remove(node)
            node._unbind()

    def tick(self) -> list[Transition]:
        """Tick the root once (as BT.CPP's `tickOnce`); the transitions since the last tick()/halt(), in order.

        A node that returned RUNNING only to let a reactive parent interrupt it
        (AsyncSequence, Repeat, RetryUntilSuccessful...) wakes the tree, which
        then ticks the root again within this same tick — at most
        `MAX_WAKE_UPS` times: BT.CPP spins on the signal while wall time runs
        (a Sleep elsewhere ends the spin), but sim time stands still in a tick.
        """
        log = self._log
        self.tick_count += 1
        if self._timers:
            self._fire_timers()
        root = self.root
        st = root.tick()
        spins = 0
        # As BT.CPP's tickOnce: the signal is looked at (and consumed) only while the root runs.
        while st is RUNNING and self.woken:
            self.woken = False
            if spins == MAX_WAKE_UPS:
                break
            spins += 1
            st = root.tick()
        self.last_status = st
        out = log[:]
        log.clear()
        return out

    def _fire_timers(self) -> None:
        """Fire the armed timers whose deadline passed since the last tick, waking the tree as BT.CPP's do."""
        armed = [n for n in self._timers if n.timer.armed]
        if not armed or self.clock is None:
            return  # the clock is read only when a timer waits on it
        now = self.clock()
        for node in armed:
            if node.timer.due(now):
                node._fire()
                self.woken = True

    def snapshot(self) -> dict[str, Any]:
        """The tree's state as JSON-serialisable data: statuses, node memory, blackboards, tick count, slots."""
        from orchestrator.bt.snapshot import snapshot_tree

        return snapshot_tree(self)

    def restore(self, snapshot: Mapping[str, Any]) -> None:
        """Put a freshly loaded copy of the same tree into the state `snapshot()` recorded.

        TreeExecutionError naming the path when the snapshot does not fit the tree's shape.
        """
        from orchestrator.bt.snapshot import restore_tree

        restore_tree(self, snapshot)

    def halt(self) -> list[Transition]:
        """Halt the whole tree (on_halted once on every RUNNING leaf); the transitions to IDLE."""
        log = self._log
        self.root.halt()
        out = log[:]
        log.clear()
        return out

    def node(self, path: str) -> TreeNode:
        """The node at `path` (KeyError naming the path if there is none)."""
        try:
            return self._nodes[path]
        except KeyError:
            raise KeyError(f"no node {path!r} in tree {self.tree_id!r}") from None

    def nodes(self) -> Iterator[TreeNode]:
        """Every node, depth first in child order."""
        return iter(list(self._nodes.values()))

    def statuses(self) -> dict[str, str]:
        """Path -> status name of every node (a snapshot, for tests and views)."""
        return {path: node.status.name for path, node in self._nodes.items()}

    def running_paths(self) -> list[str]:
        return [p for p, n in self._nodes.items() if n.status is Status.RUNNING]

    def structure(self) -> tuple:
        """The tree's shape as nested tuples (id, name, attributes, children): equal shape, equal tree."""

        def walk(node: TreeNode) -> tuple:
            children = () if isinstance(node, TreeSlot) else node.children  # runtime content
            return (node.id, node.name, tuple(node.attributes().items()), tuple(walk(c) for c in children))

        return (self.tree_id, walk(self.root))

    def subtree_blackboards(self) -> dict[str, Blackboard]:
        """Every blackboard of the tree by owner path: "" the tree's own, then each SubTree's and TreeSlot's."""
        out: dict[str, Blackboard] = {"": self.blackboard}
        for path, node in self._nodes.items():
            if isinstance(node, SubTree | TreeSlot) and node.children:
                out[path] = node.children[0].blackboard  # type: ignore[assignment]
        return out

    def __repr__(self) -> str:
        return f"<Tree {self.tree_id} {self.status.name} nodes={len(self._nodes)}>"


def as_event_transitions(transitions: list[Transition]) -> tuple[tuple[str, str, str], ...]:
    """Transitions as the plain string triples a TreeTicked event carries."""
    return tuple((t.path, t.before, t.after) for t in transitions)


__all__ = ["SubTree", "Tree", "TreeSlot", "as_event_transitions"]
