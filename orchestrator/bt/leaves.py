"""Leaf nodes: conditions and stateful actions with ports on a blackboard.

Subclass `Condition` (override `check`) or `StatefulAction` (override
`on_start` / `on_running` / `on_halted`), or wrap plain callables with
`FunctionCondition` / `FunctionAction` (what `Registry.register_action`
does). Leaves reach the world only through `self.context` (the tree's
injected context object) and `self.now()` (its sim clock); no globals.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from orchestrator.bt.core import FAILURE, RUNNING, SUCCESS, Status, TreeDefinitionError, TreeExecutionError, TreeNode
from orchestrator.bt.ports import Port


class LeafNode(TreeNode):
    """Base of leaves: validates and resolves port values (literal or `{key}`)."""

    __slots__ = ()

    def __init__(
        self,
        name: str | None = None,
        *,
        ports: Mapping[str, str] | None = None,
        id: str | None = None,
        declared: tuple[Port, ...] | None = None,
    ) -> None:
        super().__init__(name, id=id)
        decl = type(self).ports if declared is None else tuple(declared)
        given = dict(ports or {})
        for key, value in given.items():
            if not isinstance(value, str):
                raise TreeDefinitionError(f"{self.id} {self.name!r}: port {key!r} value must be a string")
        self._bind_ports(tuple(decl), given)

    @property
    def context(self) -> Any:
        """The per-tree context object (robot adapter, world access...) given to Tree."""
        return self.tree.context if self.tree is not None else None

    def now(self) -> float:
        """Sim time from the tree's clock (TreeDefinitionError if the tree has none)."""
        clock = self.tree.clock if self.tree is not None else None
        if clock is None:
            raise TreeExecutionError(self.path, "no clock: pass clock= to the Tree")
        return clock()


class Condition(LeafNode):
    """SUCCESS when `check()` is true, FAILURE when false; never RUNNING; halt does nothing."""

    __slots__ = ()
    kind = "Condition"

    def check(self) -> bool | Status:
        raise NotImplementedError(f"{type(self).__name__} does not implement check")

    def _tick(self) -> Status:
        result = self.check()
        if result is True or result is SUCCESS:
            return SUCCESS
        if result is False or result is FAILURE:
            return FAILURE
        raise TreeExecutionError(self.path, f"condition returned {result!r}, not a bool")


class StatefulAction(LeafNode):
    """An action that may take several ticks.

    A tick from IDLE (or after completion) calls `on_start`, a tick while
    RUNNING calls `on_running`; each returns RUNNING, SUCCESS or FAILURE.
    Halting it while RUNNING calls `on_halted` once and resets it to IDLE.
    """

    __slots__ = ()
    kind = "Action"

    def on_start(self) -> Status:
        raise NotImplementedError(f"{type(self).__name__} does not implement on_start")

    def on_running(self) -> Status:
        raise NotImplementedError(f"{type(self).__name__} does not implement on_running")

    def on_halted(self) -> None:
        """Called once when the action is halted while RUNNING."""

    def _tick(self) -> Status:
        if self.status is RUNNING:
            return self.on_running()
        return self.on_start()

    def _halt(self) -> None:
        if self.status is RUNNING:
            self.on_halted()


NodeFn = Callable[[Any], Any]


class FunctionAction(StatefulAction):
    """A StatefulAction whose hooks are plain callables taking the node."""

    __slots__ = ("_halted", "_running", "_start")

    def __init__(
        self,
        id: str,
        on_start: NodeFn,
        on_running: NodeFn | None = None,
        on_halted: NodeFn | None = None,
        *,
        declared: tuple[Port, ...] = (),
        name: str | None = None,
        ports: Mapping[str, str] | None = None,
    ) -> None:
        super().__init__(name, ports=ports, id=id, declared=declared)
        self._start, self._running, self._halted = on_start, on_running, on_halted

    def on_start(self) -> Status:
        return self._start(self)

    def on_running(self) -> Status:
        if self._running is None:
            raise TreeExecutionError(self.path, "returned RUNNING but has no on_running")
        return self._running(self)

    def on_halted(self) -> None:
        if self._halted is not None:
            self._halted(self)


class FunctionCondition(Condition):
    """A Condition whose check is a plain callable taking the node."""

    __slots__ = ("_check",)

    def __init__(
        self,
        id: str,
        check: NodeFn,
        *,
        declared: tuple[Port, ...] = (),
        name: str | None = None,
        ports: Mapping[str, str] | None = None,
    ) -> None:
        super().__init__(name, ports=ports, id=id, declared=declared)
        self._check = check

    def check(self) -> bool | Status:
        return self._check(self)


class AlwaysSuccess(StatefulAction):
    """SUCCESS at every tick (BTCPP's AlwaysSuccess)."""

    __slots__ = ()
    registration_id = "AlwaysSuccess"

    def on_start(self) -> Status:
        return SUCCESS


class AlwaysFailure(StatefulAction):
    """FAILURE at every tick (BTCPP's AlwaysFailure)."""

    __slots__ = ()
    registration_id = "AlwaysFailure"

    def on_start(self) -> Status:
        return FAILURE


__all__ = [
    "AlwaysFailure",
    "AlwaysSuccess",
    "Condition",
    "FunctionAction",
    "FunctionCondition",
    "LeafNode",
    "StatefulAction",
]
