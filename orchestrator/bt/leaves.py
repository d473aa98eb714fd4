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
from orchestrator.bt.ports import INPUT, OUTPUT, Port, blackboard_key

_LITERAL, _KEY, _DEFAULT = 0, 1, 2


class LeafNode(TreeNode):
    """Base of leaves: validates and resolves port values (literal or `{key}`)."""

    __slots__ = ("_decl", "_given", "_inputs", "_outputs")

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
        self._decl = {p.name: p for p in decl}
        given = dict(ports or {})
        self._given = given
        self._inputs: dict[str, tuple[int, Any, Port]] = {}
        self._outputs: dict[str, str] = {}
        for key, value in given.items():
            port = self._decl.get(key)
            if port is None:
                raise TreeDefinitionError(
                    f"{self.id} {self.name!r}: unknown port {key!r} (declared: {sorted(self._decl) or 'none'})"
                )
            if not isinstance(value, str):
                raise TreeDefinitionError(f"{self.id} {self.name!r}: port {key!r} value must be a string")
            ref = blackboard_key(value)
            if ref == "=":
                ref = key
            if port.direction == OUTPUT:
                if ref is None:
                    raise TreeDefinitionError(
                        f"{self.id} {self.name!r}: output port {key!r} needs a {{key}} reference, got {value!r}"
                    )
                self._outputs[key] = ref
                continue
            if port.direction != INPUT and ref is not None:
                self._outputs[key] = ref
            if ref is not None:
                self._inputs[key] = (_KEY, ref, port)
            else:
                try:
                    self._inputs[key] = (_LITERAL, port.convert(value), port)
                except (TypeError, ValueError) as exc:
                    raise TreeDefinitionError(
                        f"{self.id} {self.name!r}: port {key!r}={value!r} is not a valid {port.groot_type}: {exc}"
                    ) from None
        for port in decl:
            if port.name in given or port.direction == OUTPUT:
                continue
            if port.required:
                raise TreeDefinitionError(f"{self.id} {self.name!r}: required input port {port.name!r} missing")
            ref = blackboard_key(port.default) if isinstance(port.default, str) else None
            # A default may itself name a blackboard entry, as in BTCPP v4 (`default="{goal}"`).
            self._inputs[port.name] = (_KEY, ref, port) if ref else (_DEFAULT, port.default, port)

    def attributes(self) -> dict[str, str]:
        return dict(self._given)

    @property
    def declared_ports(self) -> tuple[Port, ...]:
        return tuple(self._decl.values())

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

    def get_input(self, name: str) -> Any:
        """The value of input port `name`: its literal, its blackboard entry, or its default.

        A `{key}` whose entry is not set gives the port's default, else TreeExecutionError.
        """
        try:
            how, value, port = self._inputs[name]
        except KeyError:
            raise TreeExecutionError(self.path, f"no input port {name!r}") from None
        if how != _KEY:
            return value
        try:
            found = self.blackboard.get(value)  # type: ignore[union-attr]
        except KeyError:
            default = port.default
            if port.has_default and not (isinstance(default, str) and blackboard_key(default)):
                return default  # an unset entry falls back to the port's literal default
            raise TreeExecutionError(self.path, f"input port {name!r}: blackboard has no entry {value!r}") from None
        if isinstance(found, str) and port.type is not str:
            try:
                return port.convert(found)
            except (TypeError, ValueError) as exc:
                raise TreeExecutionError(self.path, f"input port {name!r}: {exc}") from None
        return found

    def set_output(self, name: str, value: Any) -> None:
        """Write `value` to the blackboard entry that output port `name` refers to."""
        try:
            key = self._outputs[name]
        except KeyError:
            if name in self._decl and self._decl[name].direction != INPUT:
                raise TreeExecutionError(self.path, f"output port {name!r} is not connected") from None
            raise TreeExecutionError(self.path, f"no output port {name!r}") from None
        self.blackboard.set(key, value)  # type: ignore[union-attr]
        self.tree.writes += 1  # type: ignore[union-attr]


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
