"""Nodes that script or watch the blackboard, with BehaviorTree.CPP 4.10 semantics.

Script, ScriptCondition and Precondition evaluate BT.CPP's scripting language
(scripting.py); SetBlackboard/UnsetBlackboard write entries; WasEntryUpdated,
SkipUnlessUpdated and WaitValueUpdate watch an entry's write count; the Loop
nodes pop a queue into an output port. Each docstring opens with its status rules.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from typing import Any, ClassVar

from orchestrator.bt.core import FAILURE, RUNNING, SKIPPED, SUCCESS, Status, TreeExecutionError, TreeNode
from orchestrator.bt.decorators import DecoratorNode
from orchestrator.bt.leaves import Condition, StatefulAction
from orchestrator.bt.ports import (
    OUTPUT,
    AnyTypeAllowed,
    AnyValue,
    BidirectionalPort,
    InputPort,
    Port,
    blackboard_key,
    to_bool,
)
from orchestrator.bt.scripting import Script
from orchestrator.bt.scripting import to_bool as script_bool


def _status(text: Any) -> Status:
    if isinstance(text, Status):
        return text
    try:
        return Status[str(text).strip()]
    except KeyError:
        raise ValueError(f"not a NodeStatus: {text!r}") from None


_status.btcpp_type = "BT::NodeStatus"  # type: ignore[attr-defined]


class _Scripted:
    """Keeps one parsed Script per distinct text of a port (BT.CPP re-parses only when the text changes)."""

    __slots__ = ("script",)

    def __init__(self) -> None:
        self.script: Script | None = None

    def get(self, text: Any) -> Script:
        if not isinstance(text, str):
            raise TreeExecutionError("<script>", f"script {text!r} is not text")
        if self.script is None or self.script.text != text:
            self.script = Script(text)
        return self.script


class ScriptNode(StatefulAction):
    """Runs the script in `code` against the blackboard; SUCCESS (an error in the script raises)."""

    __slots__ = ("_parsed",)
    registration_id = "Script"
    ports = (InputPort("code", description="Piece of code that can be parsed"),)

    def __init__(self, name: str | None = None, *, ports: Any = None, id: str | None = None) -> None:
        super().__init__(name, ports=ports, id=id)
        self._parsed = _Scripted()
        literal = self.literal_input("code")
        if literal is not None:
            self._parsed.get(literal)  # a script that does not parse is a load error

    def on_start(self) -> Status:
        self._run_script(self._parsed.get(self.get_input("code")))
        return SUCCESS


class ScriptCondition(Condition):
    """SUCCESS when the script in `code` evaluates to true, else FAILURE."""

    __slots__ = ("_parsed",)
    registration_id = "ScriptCondition"
    ports = (
        InputPort("code", AnyTypeAllowed, description="Piece of code that can be parsed. Must return false or true"),
    )

    def __init__(self, name: str | None = None, *, ports: Any = None, id: str | None = None) -> None:
        super().__init__(name, ports=ports, id=id)
        self._parsed = _Scripted()
        literal = self.literal_input("code")
        if literal is not None:
            self._parsed.get(literal)

    def check(self) -> bool:
        return script_bool(self._run_script(self._parsed.get(self.get_input("code"))))


class Precondition(DecoratorNode):
    """Ticks its child while the script `if` is true (checked until the child starts running).

    When false, returns `else` (default FAILURE) without ticking the child;
    otherwise the child's status; a running child keeps running without a
    new check. Completion or halt resets it.
    """

    __slots__ = ("_parsed", "_running")
    registration_id = "Precondition"
    ports = (
        InputPort("else", _status, FAILURE, "Return status if condition is false"),
        InputPort("if"),
    )

    def __init__(self, child: TreeNode, *, name: str | None = None, **ports: Any) -> None:
        super().__init__(child, name=name, **ports)
        self._parsed = _Scripted()
        self._running = False
        literal = self.literal_input("if")
        if literal is not None:
            self._parsed.get(literal)

    def _memory(self) -> dict[str, Any]:
        return {"running": self._running}

    def _restore_memory(self, memory: dict[str, Any]) -> None:
        self._running = bool(memory["running"])

    def _tick(self) -> Status:
        script = self._parsed.get(self.get_input("if"))
        otherwise = self.get_input("else")
        if not self._running:
            self._running = script_bool(self._run_script(script))
        if not self._running:
            return otherwise
        st = self.child.tick()
        if st is SUCCESS or st is FAILURE:
            self.child.halt()
            self._running = False
        return st

    def _halt(self) -> None:
        self._running = False
        self._reset_children()


class SetBlackboard(StatefulAction):
    """Writes `value` (a literal, or the value of another `{entry}`) to the entry `output_key`; SUCCESS."""

    __slots__ = ()
    registration_id = "SetBlackboard"
    ports = (
        BidirectionalPort(
            "output_key", AnyTypeAllowed, description="Name of the blackboard entry where the value should be written"
        ),
        InputPort("value", AnyTypeAllowed, description="Value to be written into the output_key"),
    )

    def on_start(self) -> Status:
        raw = self._given.get("value", "")
        out = self._given.get("output_key", "")
        key = blackboard_key(out) or out
        bb = self.blackboard
        assert bb is not None
        source = blackboard_key(raw)
        if source is not None:
            if source not in bb:
                raise TreeExecutionError(self.path, f"can't find the entry {source!r} referred by [value]")
            if not bb.has_value(source):
                return FAILURE  # the entry exists (a port names it) but holds nothing yet, as in BT.CPP
            value = bb.get(source)
        else:
            value = raw
            if bb.has_value(key) and isinstance(value, str):
                value = _parse_like(bb.get(key), value, self.path)
        bb.set(key, value)
        self.tree.writes += 1  # type: ignore[union-attr]
        return SUCCESS


def _parse_like(old: Any, text: str, path: str) -> Any:
    """A string written over a typed entry takes the entry's type, as BT.CPP's `parseString`."""
    try:
        if isinstance(old, bool):
            return to_bool(text)
        if isinstance(old, int):
            return int(text)
        if isinstance(old, float):
            return float(text)
    except ValueError:
        raise TreeExecutionError(path, f"can't convert string [{text}] to {type(old).__name__}") from None
    return text


class UnsetBlackboard(StatefulAction):
    """Removes the entry `key` (nothing if it is not set); SUCCESS."""

    __slots__ = ()
    registration_id = "UnsetBlackboard"
    ports = (InputPort("key", description="Key of the entry to remove"),)

    def on_start(self) -> Status:
        self.blackboard.unset(str(self.get_input("key")))  # type: ignore[union-attr]
        self.tree.writes += 1  # type: ignore[union-attr]
        return SUCCESS


def _entry_key(node: TreeNode) -> str:
    raw = node._given.get("entry", "")
    return blackboard_key(raw) or raw


class WasEntryUpdated(Condition):
    """SUCCESS when the entry `entry` was written since this node last looked, else FAILURE."""

    __slots__ = ("_seen",)
    registration_id = "WasEntryUpdated"
    kind = "Action"
    ports = (InputPort("entry", AnyValue, description="Entry to check"),)

    def __init__(self, name: str | None = None, *, ports: Any = None, id: str | None = None) -> None:
        super().__init__(name, ports=ports, id=id)
        self._seen = 0

    def _memory(self) -> dict[str, Any]:
        return {"seen": self._seen}

    def _restore_memory(self, memory: dict[str, Any]) -> None:
        self._seen = int(memory["seen"])

    def check(self) -> bool:
        current = self.blackboard.sequence_id(_entry_key(self))  # type: ignore[union-attr]
        if current is None:
            return False
        previous, self._seen = self._seen, current
        return previous != current


class _EntryUpdated(DecoratorNode):
    """Ticks its child only when the entry `entry` was written since the last check; otherwise `if_not_updated`.

    A child that started running is ticked until it completes without a new
    check; its status is returned.
    """

    __slots__ = ("_running", "_seen")
    if_not_updated: ClassVar[Status] = SKIPPED
    ports = (InputPort("entry", AnyValue, description="Entry to check"),)

    def __init__(self, child: TreeNode, *, name: str | None = None, **ports: Any) -> None:
        super().__init__(child, name=name, **ports)
        self._seen = 0
        self._running = False

    def _memory(self) -> dict[str, Any]:
        return {"seen": self._seen, "running": self._running}

    def _restore_memory(self, memory: dict[str, Any]) -> None:
        self._seen, self._running = int(memory["seen"]), bool(memory["running"])

    def _tick(self) -> Status:
        if not self._running:
            current = self.blackboard.sequence_id(_entry_key(self))  # type: ignore[union-attr]
            if current is None:
                return self.if_not_updated
            previous, self._seen = self._seen, current
            if previous == current:
                return self.if_not_updated
        st = self.child.tick()
        self._running = st is RUNNING
        return st

    def _halt(self) -> None:
        self._running = False
        self._reset_children()


class SkipUnlessUpdated(_EntryUpdated):
    __doc__ = "SKIPPED unless the entry was written since the last check; then ticks its child. " + (
        _EntryUpdated.__doc__ or ""
    )
    __slots__ = ()
    registration_id = "SkipUnlessUpdated"
    if_not_updated = SKIPPED


class WaitValueUpdate(_EntryUpdated):
    __doc__ = "RUNNING until the entry is written; then ticks its child. " + (_EntryUpdated.__doc__ or "")
    __slots__ = ()
    registration_id = "WaitValueUpdate"
    if_not_updated = RUNNING


class _Loop(DecoratorNode):
    """Pops the next value of `queue` into `value` and ticks its child, once per value.

    RUNNING while values remain or the child runs; FAILURE as soon as the
    child fails; when the queue is empty, `if_empty` (default SUCCESS). A
    literal queue is "a;b;c"; an entry holding a list or deque is consumed in
    place, one holding a string is parsed once per run.
    """

    __slots__ = ("_current", "_running")
    item: ClassVar[Callable[[str], Any]] = str

    def __init__(self, child: TreeNode, *, name: str | None = None, **ports: Any) -> None:
        super().__init__(child, name=name, **ports)
        self._running = False
        self._current: deque[Any] | None = None
        raw = self._given.get("queue", "")
        if blackboard_key(raw) is None:
            self._parse(raw)  # a bad literal is a load error

    def _parse(self, text: str) -> deque[Any]:
        try:
            return deque(type(self).item(part) for part in text.split(";") if part != "")
        except ValueError as exc:
            from orchestrator.bt.core import TreeDefinitionError

            raise TreeDefinitionError(f"{self.id} {self.name!r}: queue {text!r}: {exc}") from None

    def _memory(self) -> dict[str, Any]:
        return {"running": self._running, "queue": None if self._current is None else list(self._current)}

    def _restore_memory(self, memory: dict[str, Any]) -> None:
        self._running = bool(memory["running"])
        queue = memory["queue"]
        self._current = deque(queue) if queue is not None else None

    def _tick(self) -> Status:
        raw = self._given.get("queue", "")
        key = blackboard_key(raw)
        if self.status is not RUNNING:
            self._running = False
            self._current = self._parse(raw) if key is None else None
        popped = False
        if not self._running:
            if key is not None:
                found = self.blackboard.get(key, None)  # type: ignore[union-attr]
                if isinstance(found, deque):
                    self._current = found
                elif isinstance(found, list | tuple):
                    if self._current is None:
                        self._current = deque(found)
                elif isinstance(found, str):
                    if self._current is None:
                        self._current = self._parse(found)
                elif found is not None or key in self.blackboard:  # type: ignore[operator]
                    raise TreeExecutionError(self.path, "port 'queue' must hold a list, a deque or a string")
            if self._current:
                value = self._current.popleft()
                popped = True
                if "value" in self._outputs:
                    self.set_output("value", value)
        if not popped and not self._running:
            return self.get_input("if_empty")
        st = self.child.tick()
        self._running = st is RUNNING
        if st is SUCCESS or st is FAILURE:
            self.child.halt()
        return FAILURE if st is FAILURE else RUNNING

    def _halt(self) -> None:
        self._running = False
        self._reset_children()


def _loop(type_name: str, item: Callable[[str], Any], port_type: Any) -> type[_Loop]:
    return type(
        f"Loop{type_name}",
        (_Loop,),
        {
            "__slots__": (),
            "__doc__": _Loop.__doc__,
            "__module__": __name__,
            "registration_id": f"Loop{type_name}",
            "item": staticmethod(item),
            "ports": (
                Port("value", OUTPUT, port_type),
                InputPort(
                    "if_empty", _status, SUCCESS, "Status to return if queue is empty: SUCCESS, FAILURE, SKIPPED"
                ),
                BidirectionalPort("queue", AnyTypeAllowed),
            ),
        },
    )


LoopInt = _loop("Int", int, int)
LoopDouble = _loop("Double", float, float)
LoopBool = _loop("Bool", to_bool, bool)
LoopString = _loop("String", str, str)

__all__ = [
    "LoopBool",
    "LoopDouble",
    "LoopInt",
    "LoopString",
    "Precondition",
    "ScriptCondition",
    "ScriptNode",
    "SetBlackboard",
    "SkipUnlessUpdated",
    "UnsetBlackboard",
    "WaitValueUpdate",
    "WasEntryUpdated",
]
