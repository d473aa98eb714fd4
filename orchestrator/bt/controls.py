"""Sequence and fallback control nodes with BehaviorTree.CPP 4.10 semantics, plus Nav2's RecoveryNode.

Each docstring opens with the node's status rules. A SKIPPED child counts as
done and is passed over; a node whose children were all skipped is SKIPPED.
Deliberate difference from BTCPP: reactive nodes leave earlier, completed
children at their status instead of resetting them to IDLE (a completed node
restarts when ticked anyway), so a steadily running tree records no transitions.
Parallel nodes live in parallel.py, IfThenElse/WhileDoElse/Switch/TryCatch in branching.py.
"""

from __future__ import annotations

from typing import Any

from orchestrator.bt.core import (
    FAILURE,
    IDLE,
    RUNNING,
    SKIPPED,
    SUCCESS,
    Status,
    TreeDefinitionError,
    TreeExecutionError,
    TreeNode,
    check_children,
)
from orchestrator.bt.ports import InputPort


class ControlNode(TreeNode):
    """Base of nodes with one or more children; ports take literals or `{key}`, read when ticked."""

    __slots__ = ()
    kind = "Control"
    min_children = 1
    max_children: int | None = None
    #: Child counts checked only when ticked, as BT.CPP does (IfThenElse, WhileDoElse); None: none.
    required_children: tuple[int, ...] | None = None

    def __init__(self, *children: TreeNode, name: str | None = None, **ports: Any) -> None:
        super().__init__(name)
        check_children(self, children, self.min_children, self.max_children)
        self.children = tuple(children)
        declared = {p.name: p for p in type(self).ports}
        given = {}
        for key, value in ports.items():
            port = declared.get(key)
            if value is None or (port is not None and not isinstance(value, str) and port.default == value):
                continue  # a Python default, not something the tree says
            given[key] = value
        self._bind_ports(type(self).ports, given)

    def _int(self, port: str) -> int:
        """An int port's value now (literal, default or blackboard entry)."""
        value = self.get_input(port, strict=True)
        if isinstance(value, bool) or not isinstance(value, int):
            raise TreeExecutionError(self.path, f"port {port!r}: {value!r} is not an integer")
        return value

    def _halt_after(self, index: int) -> None:
        children = self.children
        for j in range(index + 1, len(children)):
            if children[j].status is not IDLE:
                children[j].halt()

    def _check_literal(self, port: str, ok: bool, message: str) -> None:
        if self.literal_input(port) is not None and not ok:
            raise TreeDefinitionError(f"{self.id} {self.name!r}: {message}")


class _IndexedControl(ControlNode):
    """A control that resumes at a remembered child and counts skipped children."""

    __slots__ = ("_index", "_skipped")

    def __init__(self, *children: TreeNode, name: str | None = None, **ports: Any) -> None:
        super().__init__(*children, name=name, **ports)
        self._index = 0
        self._skipped = 0

    def _memory(self) -> dict[str, Any]:
        return {"index": self._index, "skipped": self._skipped}

    def _restore_memory(self, memory: dict[str, Any]) -> None:
        self._index, self._skipped = int(memory["index"]), int(memory["skipped"])

    def _halt(self) -> None:
        self._index = 0
        self._skipped = 0
        self._reset_children()


class Sequence(_IndexedControl):
    """Ticks children in order, resuming at the RUNNING one.

    SUCCESS when all succeed (or are skipped); FAILURE as soon as one fails;
    RUNNING while a child runs (earlier children are not re-ticked); SKIPPED
    when every child was skipped. On completion or halt every child is reset
    and the next tick starts at the first child.
    """

    __slots__ = ()
    registration_id = "Sequence"

    def _tick(self) -> Status:
        children = self.children
        n = len(children)
        if self.status is not RUNNING:
            self._skipped = 0
        i = self._index
        while i < n:
            st = children[i].tick()
            if st is SUCCESS:
                i += 1
            elif st is RUNNING:
                self._index = i
                return RUNNING
            elif st is SKIPPED:
                i += 1
                self._skipped += 1
            else:
                self._index = 0
                self._reset_children()
                return FAILURE
        all_skipped = self._skipped == n
        self._index = self._skipped = 0
        self._reset_children()
        return SKIPPED if all_skipped else SUCCESS


class AsyncSequence(Sequence):
    """A Sequence that returns RUNNING after each child that succeeds at once, so a reactive parent can interrupt it.

    Each such yield wakes the tree, which ticks again within the same tick (BT.CPP's tickOnce).
    """

    __slots__ = ()
    registration_id = "AsyncSequence"

    def _tick(self) -> Status:
        children = self.children
        n = len(children)
        if self.status is not RUNNING:
            self._skipped = 0
        i = self._index
        while i < n:
            child = children[i]
            fresh = child.status is not RUNNING
            st = child.tick()
            if st is SUCCESS:
                i += 1
                if fresh and i < n:
                    self._index = i
                    self._wake_up()
                    return RUNNING
            elif st is RUNNING:
                self._index = i
                return RUNNING
            elif st is SKIPPED:
                i += 1
                self._skipped += 1
            else:
                self._index = 0
                self._reset_children()
                return FAILURE
        all_skipped = self._skipped == n
        self._index = self._skipped = 0
        self._reset_children()
        return SKIPPED if all_skipped else SUCCESS


class SequenceWithMemory(_IndexedControl):
    """Like Sequence, but a failure does not rewind it.

    SUCCESS when all succeed; RUNNING while a child runs, and after each child
    that succeeded at once (the tree is woken and ticks again, as in BTCPP);
    FAILURE when one fails — the failed child and those after it are reset,
    the earlier ones keep their SUCCESS and are not ticked again: the next tick
    retries the failed child. Halt resets the children but keeps the position.
    """

    __slots__ = ()
    registration_id = "SequenceWithMemory"

    def _tick(self) -> Status:
        children = self.children
        n = len(children)
        if self.status is not RUNNING:
            self._skipped = 0
        while self._index < n:
            child = children[self._index]
            fresh = child.status is not RUNNING
            st = child.tick()
            if st is SUCCESS:
                self._index += 1
                if fresh and self._index < n:
                    self._wake_up()
                    return RUNNING
            elif st is RUNNING:
                return RUNNING
            elif st is SKIPPED:
                self._index += 1
                self._skipped += 1
            else:
                for child in children[self._index :]:
                    child.halt()
                return FAILURE
        all_skipped = self._skipped == n
        self._index = self._skipped = 0
        self._reset_children()
        return SKIPPED if all_skipped else SUCCESS

    def _halt(self) -> None:
        self._reset_children()


class ReactiveSequence(ControlNode):
    """Ticks every child from the first on each tick.

    SUCCESS when all succeed; FAILURE as soon as one fails (all children are
    reset, a running later one halted); RUNNING when a child runs — children
    after it are halted; SKIPPED when all were skipped. Halt resets every child.
    """

    __slots__ = ()
    registration_id = "ReactiveSequence"

    def _tick(self) -> Status:
        all_skipped = True
        for i, child in enumerate(self.children):
            st = child.tick()
            if st is SUCCESS:
                all_skipped = False
            elif st is RUNNING:
                self._halt_after(i)
                return RUNNING
            elif st is not SKIPPED:
                self._reset_children()
                return FAILURE
        self._reset_children()
        return SKIPPED if all_skipped else SUCCESS


class Fallback(_IndexedControl):
    """Ticks children in order until one does not fail, resuming at the RUNNING one.

    SUCCESS as soon as one succeeds; FAILURE when all fail (or are skipped);
    RUNNING while a child runs; SKIPPED when every child was skipped. On
    completion or halt every child is reset.
    """

    __slots__ = ()
    registration_id = "Fallback"
    asynchronous = False

    def _tick(self) -> Status:
        children = self.children
        n = len(children)
        if self.status is not RUNNING:
            self._skipped = 0
        i = self._index
        asynchronous = self.asynchronous
        while i < n:
            child = children[i]
            fresh = asynchronous and child.status is not RUNNING
            st = child.tick()
            if st is FAILURE:
                i += 1
                if fresh and i < n:
                    self._index = i
                    self._wake_up()
                    return RUNNING
            elif st is RUNNING:
                self._index = i
                return RUNNING
            elif st is SKIPPED:
                i += 1
                self._skipped += 1
            else:
                self._index = 0
                self._reset_children()
                return SUCCESS
        all_skipped = self._skipped == n
        self._index = self._skipped = 0
        self._reset_children()
        return SKIPPED if all_skipped else FAILURE


class AsyncFallback(Fallback):
    """A Fallback that returns RUNNING after each child that fails at once, so a reactive parent can interrupt it."""

    __slots__ = ()
    registration_id = "AsyncFallback"
    asynchronous = True


class ReactiveFallback(ControlNode):
    """Ticks every child from the first on each tick until one does not fail.

    SUCCESS as soon as one succeeds (all children reset); FAILURE when all
    fail; RUNNING when a child runs — children after it are halted; SKIPPED
    when all were skipped.
    """

    __slots__ = ()
    registration_id = "ReactiveFallback"

    def _tick(self) -> Status:
        all_skipped = True
        for i, child in enumerate(self.children):
            st = child.tick()
            if st is FAILURE:
                all_skipped = False
            elif st is RUNNING:
                self._halt_after(i)
                return RUNNING
            elif st is not SKIPPED:
                self._reset_children()
                return SUCCESS
        self._reset_children()
        return SKIPPED if all_skipped else FAILURE


class RecoveryNode(ControlNode):
    """Nav2's RecoveryNode: a primary child and a recovery child.

    SUCCESS when the primary succeeds. When it fails, the recovery runs; if
    the recovery succeeds the primary is retried in the same tick, up to
    `number_of_retries` times (read on every tick, as Nav2 does), then
    FAILURE; a failed recovery is FAILURE. RUNNING while either runs. A
    skipped primary makes it SKIPPED; a skipped recovery is FAILURE without
    counting a retry (Nav2). Completion or halt resets the retry count.
    """

    __slots__ = ("_current", "_retries")
    registration_id = "RecoveryNode"
    min_children = max_children = 2
    ports = (InputPort("number_of_retries", int, 1, "Number of retries"),)

    def __init__(
        self, primary: TreeNode, recovery: TreeNode, *, number_of_retries: int | str = 1, name: str | None = None
    ) -> None:
        super().__init__(primary, recovery, name=name, number_of_retries=number_of_retries)
        limit = self.literal_input("number_of_retries")
        self._check_literal("number_of_retries", limit is None or limit >= 0, "number_of_retries must be >= 0")
        self._current = 0
        self._retries = 0

    def _memory(self) -> dict[str, Any]:
        return {"current": self._current, "retries": self._retries}

    def _restore_memory(self, memory: dict[str, Any]) -> None:
        self._current, self._retries = int(memory["current"]), int(memory["retries"])

    def _tick(self) -> Status:
        primary, recovery = self.children
        limit = self._int("number_of_retries")
        while self._retries <= limit:
            if self._current == 0:
                st = primary.tick()
                if st is RUNNING:
                    return RUNNING
                if st is SKIPPED:
                    self._halt()
                    return SKIPPED
                if st is SUCCESS:
                    self._halt()
                    return SUCCESS
                if self._retries >= limit:
                    self._halt()
                    return FAILURE
                primary.halt()
                self._current = 1
            else:
                st = recovery.tick()
                if st is RUNNING:
                    return RUNNING
                if st is SKIPPED:  # no recovery possible; not a retry, and the count is kept (Nav2)
                    self._current = 0
                    recovery.halt()
                    primary.halt()
                    return FAILURE
                if st is FAILURE:
                    self._halt()
                    return FAILURE
                recovery.halt()
                self._retries += 1
                self._current = 0
        self._halt()
        return FAILURE

    def _halt(self) -> None:
        self._current = 0
        self._retries = 0
        self._reset_children()
