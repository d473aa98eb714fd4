"""Control nodes with BehaviorTree.CPP v4 semantics, plus Nav2's RecoveryNode.

Each docstring opens with the node's status rules. Deliberate difference from
BTCPP: reactive nodes leave earlier, completed children at their status
instead of resetting them to IDLE (a completed node restarts when ticked
anyway), so a steadily running tree records no transitions.
"""

from __future__ import annotations

from orchestrator.bt.core import (
    FAILURE,
    IDLE,
    RUNNING,
    SUCCESS,
    Status,
    TreeDefinitionError,
    TreeExecutionError,
    TreeNode,
    check_children,
)
from orchestrator.bt.ports import InputPort, blackboard_key, format_value


class ControlNode(TreeNode):
    """Base of nodes with one or more children."""

    __slots__ = ()
    kind = "Control"
    min_children = 1
    max_children: int | None = None
    #: Count ports that may name a blackboard entry (`{key}`), read when the node starts.
    blackboard_ports: frozenset[str] = frozenset()

    def _count(self, port: str) -> int:
        """The value of an int port given as a literal or as `{key}` (resolved now)."""
        value = getattr(self, port)
        if isinstance(value, int):
            return value
        key = blackboard_key(value) or ""
        try:
            resolved = self.blackboard.get(key) if self.blackboard is not None else None
            if isinstance(resolved, bool) or resolved is None:
                raise ValueError
            return int(resolved)
        except KeyError:
            raise TreeExecutionError(self.path, f"port {port!r}: blackboard has no entry {key!r}") from None
        except (TypeError, ValueError):
            raise TreeExecutionError(self.path, f"port {port!r}: blackboard entry {key!r} is not an integer") from None

    def __init__(self, *children: TreeNode, name: str | None = None) -> None:
        super().__init__(name)
        check_children(self, children, self.min_children, self.max_children)
        self.children = tuple(children)

    def _halt_after(self, index: int) -> None:
        children = self.children
        for j in range(index + 1, len(children)):
            if children[j].status is not IDLE:
                children[j].halt()

    def attributes(self) -> dict[str, str]:
        out = {}
        for port in self.ports:
            value = getattr(self, port.name)
            if not port.has_default or value != port.default:
                out[port.name] = format_value(value)
        return out


class Sequence(ControlNode):
    """Ticks children in order, resuming at the RUNNING one.

    SUCCESS when all succeed; FAILURE as soon as one fails; RUNNING while a
    child runs (earlier children are not re-ticked). On completion or halt
    every child is reset and the next tick starts at the first child.
    """

    __slots__ = ("_index",)
    registration_id = "Sequence"

    def __init__(self, *children: TreeNode, name: str | None = None) -> None:
        super().__init__(*children, name=name)
        self._index = 0

    def _tick(self) -> Status:
        children = self.children
        n = len(children)
        i = self._index
        while i < n:
            st = children[i].tick()
            if st is SUCCESS:
                i += 1
            elif st is RUNNING:
                self._index = i
                return RUNNING
            else:
                self._index = 0
                self._reset_children()
                return FAILURE
        self._index = 0
        self._reset_children()
        return SUCCESS

    def _halt(self) -> None:
        self._index = 0
        self._reset_children()


class SequenceWithMemory(ControlNode):
    """Like Sequence, but a failure does not rewind it.

    SUCCESS when all succeed; RUNNING while a child runs; FAILURE when one
    fails — the failed child and those after it are reset, the earlier ones
    keep their SUCCESS and are not ticked again: the next tick retries the
    failed child. Halt resets the children but keeps the position (BTCPP v4).
    """

    __slots__ = ("_index",)
    registration_id = "SequenceWithMemory"

    def __init__(self, *children: TreeNode, name: str | None = None) -> None:
        super().__init__(*children, name=name)
        self._index = 0

    def _tick(self) -> Status:
        children = self.children
        n = len(children)
        while self._index < n:
            st = children[self._index].tick()
            if st is SUCCESS:
                self._index += 1
            elif st is RUNNING:
                return RUNNING
            else:
                for child in children[self._index :]:
                    child.halt()
                return FAILURE
        self._index = 0
        self._reset_children()
        return SUCCESS


class ReactiveSequence(ControlNode):
    """Ticks every child from the first on each tick.

    SUCCESS when all succeed; FAILURE as soon as one fails (all children are
    reset, a running later one halted); RUNNING when a child runs — children
    after it are halted. Halt resets every child.
    """

    __slots__ = ()
    registration_id = "ReactiveSequence"

    def _tick(self) -> Status:
        children = self.children
        i = 0
        for child in children:
            st = child.tick()
            if st is SUCCESS:
                i += 1
                continue
            if st is RUNNING:
                self._halt_after(i)
                return RUNNING
            self._reset_children()
            return FAILURE
        self._reset_children()
        return SUCCESS


class Fallback(ControlNode):
    """Ticks children in order until one does not fail, resuming at the RUNNING one.

    SUCCESS as soon as one succeeds; FAILURE when all fail; RUNNING while a
    child runs. On completion or halt every child is reset.
    """

    __slots__ = ("_index",)
    registration_id = "Fallback"

    def __init__(self, *children: TreeNode, name: str | None = None) -> None:
        super().__init__(*children, name=name)
        self._index = 0

    def _tick(self) -> Status:
        children = self.children
        n = len(children)
        i = self._index
        while i < n:
            st = children[i].tick()
            if st is FAILURE:
                i += 1
            elif st is RUNNING:
                self._index = i
                return RUNNING
            else:
                self._index = 0
                self._reset_children()
                return SUCCESS
        self._index = 0
        self._reset_children()
        return FAILURE

    def _halt(self) -> None:
        self._index = 0
        self._reset_children()


class ReactiveFallback(ControlNode):
    """Ticks every child from the first on each tick until one does not fail.

    SUCCESS as soon as one succeeds (all children reset); FAILURE when all
    fail; RUNNING when a child runs — children after it are halted.
    """

    __slots__ = ()
    registration_id = "ReactiveFallback"

    def _tick(self) -> Status:
        children = self.children
        i = 0
        for child in children:
            st = child.tick()
            if st is FAILURE:
                i += 1
                continue
            if st is RUNNING:
                self._halt_after(i)
                return RUNNING
            self._reset_children()
            return SUCCESS
        self._reset_children()
        return FAILURE


class Parallel(ControlNode):
    """Ticks every child not yet completed, each tick.

    SUCCESS once `success_count` children succeeded; FAILURE once
    `failure_count` failed or success became impossible; else RUNNING.
    Thresholds below 0 count from the number of children (-1: all). On
    completion or halt every child is reset (running ones halted).
    """

    __slots__ = ("_done", "_need_f", "_need_s", "_nf", "_ns", "failure_count", "success_count")
    registration_id = "Parallel"
    ports = (
        InputPort("success_count", int, -1, "children that must succeed (-1: all)"),
        InputPort("failure_count", int, 1, "children that may fail before FAILURE (-1: all)"),
    )

    def __init__(
        self, *children: TreeNode, success_count: int = -1, failure_count: int = 1, name: str | None = None
    ) -> None:
        super().__init__(*children, name=name)
        n = len(self.children)
        self.success_count = success_count
        self.failure_count = failure_count
        self._need_s = n + success_count + 1 if success_count < 0 else success_count
        self._need_f = n + failure_count + 1 if failure_count < 0 else failure_count
        for port, need in (("success_count", self._need_s), ("failure_count", self._need_f)):
            if not 0 < need <= n:
                raise TreeDefinitionError(
                    f"Parallel {self.name!r}: {port}={getattr(self, port)} does not fit {n} children"
                )
        self._done = [False] * n
        self._ns = self._nf = 0

    def _tick(self) -> Status:
        done = self._done
        n = len(done)
        for i, child in enumerate(self.children):
            if not done[i]:
                st = child.tick()
                if st is SUCCESS:
                    done[i] = True
                    self._ns += 1
                elif st is FAILURE:
                    done[i] = True
                    self._nf += 1
            if self._ns >= self._need_s:
                self._halt()
                return SUCCESS
            if n - self._nf < self._need_s or self._nf >= self._need_f:
                self._halt()
                return FAILURE
        return RUNNING

    def _halt(self) -> None:
        self._done = [False] * len(self.children)
        self._ns = self._nf = 0
        self._reset_children()


class RecoveryNode(ControlNode):
    """Nav2's RecoveryNode: a primary child and a recovery child.

    SUCCESS when the primary succeeds. When it fails, the recovery runs; if
    the recovery succeeds the primary is retried in the same tick, up to
    `number_of_retries` times, then FAILURE; a failed recovery is FAILURE.
    RUNNING while either runs. Completion or halt resets the retry count.
    """

    __slots__ = ("_current", "_limit", "_retries", "number_of_retries")
    registration_id = "RecoveryNode"
    min_children = max_children = 2
    ports = (InputPort("number_of_retries", int, 1, "times the primary is retried after a recovery"),)
    blackboard_ports = frozenset({"number_of_retries"})

    def __init__(
        self, primary: TreeNode, recovery: TreeNode, *, number_of_retries: int | str = 1, name: str | None = None
    ) -> None:
        super().__init__(primary, recovery, name=name)
        if isinstance(number_of_retries, int) and number_of_retries < 0:
            raise TreeDefinitionError(f"RecoveryNode {self.name!r}: number_of_retries must be >= 0")
        self.number_of_retries = number_of_retries
        self._current = 0
        self._retries = 0
        self._limit: int | None = None

    def _tick(self) -> Status:
        primary, recovery = self.children
        if self._limit is None:  # a fresh start: read a {key} count now, as BTCPP does
            self._limit = self._count("number_of_retries")
        limit = self._limit
        while self._retries <= limit:
            if self._current == 0:
                st = primary.tick()
                if st is RUNNING:
                    return RUNNING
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
        self._limit = None
        self._reset_children()
