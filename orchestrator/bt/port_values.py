"""Port values of a node: how each declared port was given (literal, `{key}` or default) and reading them.

`PortValues` is the part of every node that checks the XML's port strings
against the node type's declared ports once, then answers `get_input` /
`set_output` while the tree runs, as BT.CPP's getInput/setOutput do. It holds
no tick logic (core.py) and no declarations (ports.py).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, ClassVar

from orchestrator.bt.errors import TreeDefinitionError, TreeExecutionError

if TYPE_CHECKING:
    from orchestrator.bt.ports import Blackboard, Port
    from orchestrator.bt.tree import Tree

_LITERAL, _KEY, _DEFAULT = 0, 1, 2


class PortValues:
    """Mixin of TreeNode: the node's given ports and their values."""

    __slots__ = ("_decl", "_given", "_inputs", "_outputs")

    # Set by TreeNode.
    id: str
    name: str
    path: str
    blackboard: Blackboard | None
    tree: Tree | None
    ports: ClassVar[tuple[Port, ...]]

    def _bind_ports(self, declared: tuple[Port, ...], given: Mapping[str, Any]) -> None:
        """Check `given` (port -> literal string, value, or `{key}`) against `declared`; keep how to read each."""
        from orchestrator.bt.ports import INPUT, OUTPUT, blackboard_key

        self._decl = {p.name: p for p in declared}
        self._given = {}
        self._inputs = {}
        self._outputs = {}
        for key, value in given.items():
            port = self._decl.get(key)
            if port is None:
                raise TreeDefinitionError(
                    f"{self.id} {self.name!r}: unknown port {key!r} (declared: {sorted(self._decl) or 'none'})"
                )
            if not isinstance(value, str):
                if port.direction == OUTPUT:
                    raise TreeDefinitionError(f"{self.id} {self.name!r}: port {key!r} value must be a string")
                self._given[key] = _format(value)
                self._inputs[key] = (_LITERAL, value, port)
                continue
            self._given[key] = value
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
        for port in declared:
            if port.name in given or port.direction == OUTPUT:
                continue
            if port.required:
                raise TreeDefinitionError(f"{self.id} {self.name!r}: required input port {port.name!r} missing")
            ref = blackboard_key(port.default) if isinstance(port.default, str) else None
            # A default may itself name a blackboard entry, as in BTCPP v4 (`default="{goal}"`).
            self._inputs[port.name] = (_KEY, ref, port) if ref else (_DEFAULT, port.default, port)

    def literal_input(self, name: str) -> Any:
        """The literal (or default) value of input port `name`, or None when it names a blackboard entry."""
        how, value, _ = self._inputs[name]
        return None if how == _KEY else value

    def get_input(self, name: str, *, strict: bool = False) -> Any:
        """The value of input port `name`: its literal, its blackboard entry, or its default.

        A `{key}` whose entry is not set gives the port's default (unless `strict`), else TreeExecutionError.
        """
        try:
            how, value, port = self._inputs[name]
        except KeyError:
            raise TreeExecutionError(self.path, f"no input port {name!r}") from None
        if how != _KEY:
            return value
        from orchestrator.bt.ports import blackboard_key

        try:
            found = self.blackboard.get(value)  # type: ignore[union-attr]
        except KeyError:
            default = port.default
            if not strict and port.has_default and not (isinstance(default, str) and blackboard_key(default)):
                return default  # an unset entry falls back to the port's literal default
            raise TreeExecutionError(self.path, f"input port {name!r}: blackboard has no entry {value!r}") from None
        if port.type not in _UNTYPED:
            try:
                return port.coerce(found)
            except (TypeError, ValueError):
                want = "an integer" if issubclass(port.type, int) else f"a valid {port.groot_type}"  # type: ignore[arg-type]
                raise TreeExecutionError(
                    self.path, f"input port {name!r}: blackboard entry {value!r}={found!r} is not {want}"
                ) from None
        return found

    def set_output(self, name: str, value: Any) -> None:
        """Write `value` to the blackboard entry that output port `name` refers to."""
        try:
            key = self._outputs[name]
        except KeyError:
            if name in self._decl and self._decl[name].direction != "input":
                raise TreeExecutionError(self.path, f"output port {name!r} is not connected") from None
            raise TreeExecutionError(self.path, f"no output port {name!r}") from None
        self.blackboard.set(key, value)  # type: ignore[union-attr]
        self.tree.writes += 1  # type: ignore[union-attr]

    @property
    def declared_ports(self) -> tuple[Port, ...]:
        return tuple(self._decl.values()) if self._decl else tuple(type(self).ports)


def _untyped() -> frozenset[Any]:
    from orchestrator.bt.ports import AnyTypeAllowed, AnyValue

    return frozenset({str, object, AnyTypeAllowed, AnyValue})


def _format(value: Any) -> str:
    return ("true" if value else "false") if isinstance(value, bool) else str(value)


_UNTYPED = _untyped()
