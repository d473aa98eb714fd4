"""Time-based nodes with BehaviorTree.CPP 4.10 semantics: Timeout, Delay and Sleep.

Each docstring opens with the node's status rules. Time comes only from the
tree's injected clock (seconds of sim time), never the wall clock: where
BTCPP's timer thread fires, these nodes compare the clock at the next tick.
"""

from __future__ import annotations

from typing import Any

from orchestrator.bt.core import FAILURE, RUNNING, SKIPPED, SUCCESS, Status, TreeExecutionError, TreeNode
from orchestrator.bt.decorators import DecoratorNode
from orchestrator.bt.leaves import StatefulAction
from orchestrator.bt.ports import InputPort


class UnsignedInt(int):
    """An int port type that BTCPP declares `unsigned int` (rejects negative literals)."""

    btcpp_type = "unsigned int"

    def __new__(cls, value: Any) -> UnsignedInt:
        number = int(value)
        if number < 0:
            raise ValueError(f"{value!r} is negative")
        return super().__new__(cls, number)


def _clock(node: TreeNode) -> float:
    clock = node.tree.clock if node.tree is not None else None
    if clock is None:
        raise TreeExecutionError(node.path, f"{node.id} needs a clock: pass clock= to the Tree")
    return clock()


def _elapsed_ms(now: float, start: float) -> float:
    """Milliseconds from `start` to `now`, rounded to the microsecond so float seconds compare exactly at ties."""
    return round((now - start) * 1_000_000) / 1000.0


def _msec(node: TreeNode, port: str) -> int:
    value = node.get_input(port)
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise TreeExecutionError(node.path, f"port {port!r}: {value!r} is not a non-negative integer")
    return int(value)


class _Timed(DecoratorNode):
    __slots__ = ("_fired", "_start", "_started")

    def __init__(self, child: TreeNode, *, name: str | None = None, **ports: Any) -> None:
        super().__init__(child, name=name, **ports)
        self._start = 0.0
        self._started = self._fired = False

    def _memory(self) -> dict[str, Any]:
        return {"start": self._start, "started": self._started, "fired": self._fired}

    def _restore_memory(self, memory: dict[str, Any]) -> None:
        self._start, self._started = float(memory["start"]), bool(memory["started"])
        self._fired = bool(memory["fired"])

    def _halt(self) -> None:
        self._started = self._fired = False
        self._reset_children()


class Timeout(_Timed):
    """Fails a child that runs for `msec` milliseconds of sim time or more.

    The clock starts at the tick that starts the child. A tick at or past the
    deadline halts the child and returns FAILURE without ticking it; before
    it, the child's status is returned. `msec=0` disables the limit.
    """

    __slots__ = ()
    registration_id = "Timeout"
    ports = (
        InputPort(
            "msec", UnsignedInt, description="After a certain amount of time, halt() the child if it is still running."
        ),
    )

    def __init__(self, child: TreeNode, msec: int | str, *, name: str | None = None) -> None:
        if isinstance(msec, int) and msec < 0:
            from orchestrator.bt.core import TreeDefinitionError

            raise TreeDefinitionError(f"Timeout {name or 'Timeout'!r}: msec must be >= 0")
        super().__init__(child, name=name, msec=msec)

    def _tick(self) -> Status:
        msec = _msec(self, "msec")
        now = _clock(self)
        if not self._started:
            self._started = True
            self._start = now
        elif msec and _elapsed_ms(now, self._start) >= msec:
            self._started = False
            if self.child.status is RUNNING:
                self._wake_up()  # BT.CPP's timer halts the child and wakes the tree when it fires
            self.child.halt()
            return FAILURE
        st = self.child.tick()
        if st is SUCCESS or st is FAILURE:
            self._started = False
            self.child.halt()
        return st


class Delay(_Timed):
    """Waits `delay_msec` milliseconds of sim time, then ticks its child and returns its status.

    RUNNING while waiting (the first tick always waits) and while the child
    runs; when the child completes, the next tick waits again. Halt resets it.
    """

    __slots__ = ()
    registration_id = "Delay"
    ports = (InputPort("delay_msec", UnsignedInt, description="Tick the child after a few milliseconds"),)

    def __init__(self, child: TreeNode, delay_msec: int | str, *, name: str | None = None) -> None:
        super().__init__(child, name=name, delay_msec=delay_msec)

    def _tick(self) -> Status:
        msec = _msec(self, "delay_msec")
        now = _clock(self)
        if not self._started:
            self._started = True
            self._fired = False
            self._start = now
            return RUNNING
        if _elapsed_ms(now, self._start) < msec:
            return RUNNING
        if not self._fired:
            self._fired = True
            self._wake_up()  # BT.CPP's timer wakes the tree when the delay ends
        st = self.child.tick()
        if st is SUCCESS or st is FAILURE or st is SKIPPED:
            self._started = False
            self.child.halt()
        return st


class Sleep(StatefulAction):
    """RUNNING until `msec` milliseconds of sim time passed since it started, then SUCCESS (at once if 0)."""

    __slots__ = ("_msec", "_start")
    registration_id = "Sleep"
    ports = (InputPort("msec", UnsignedInt),)

    def __init__(self, name: str | None = None, *, ports: Any = None, id: str | None = None) -> None:
        super().__init__(name, ports=ports, id=id)
        self._start = 0.0
        self._msec = 0

    def _memory(self) -> dict[str, Any]:
        return {"start": self._start, "msec": self._msec}

    def _restore_memory(self, memory: dict[str, Any]) -> None:
        self._start, self._msec = float(memory["start"]), int(memory["msec"])

    def on_start(self) -> Status:
        msec = _msec(self, "msec")
        if msec <= 0:
            return SUCCESS
        self._start, self._msec = _clock(self), msec
        return RUNNING

    def on_running(self) -> Status:
        if _elapsed_ms(_clock(self), self._start) < self._msec:
            return RUNNING
        self._wake_up()  # BT.CPP's timer wakes the tree when the sleep ends
        return SUCCESS


__all__ = ["Delay", "Sleep", "Timeout", "UnsignedInt"]
