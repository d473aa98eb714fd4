"""Time-based nodes with BehaviorTree.CPP 4.10 semantics: Timeout, Delay and Sleep.

Each docstring opens with the node's status rules. Time comes only from the
tree's injected clock (seconds of sim time), never the wall clock: where
BT.CPP's timer thread fires, the tree fires the node's `_Timer` before the
first tick at or after its deadline, and the node acts on it when ticked.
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


class _Timer:
    """BT.CPP's timer thread in sim time: armed at a start time for `msec`, it fires once the clock passes.

    Firing wakes the tree (BT.CPP's timer emits the wake-up signal); the tree
    fires due timers before each tick (`Tree.tick`), so a timer that ran out
    between two ticks has fired even if its node is halted in the next one.
    """

    __slots__ = ("armed", "fired", "msec", "start")

    def __init__(self) -> None:
        self.armed = self.fired = False
        self.start = 0.0
        self.msec = 0

    def arm(self, start: float, msec: int) -> None:
        self.armed, self.fired, self.start, self.msec = True, False, start, msec

    def cancel(self) -> None:
        self.armed = False

    def due(self, now: float) -> bool:
        return _elapsed_ms(now, self.start) >= self.msec

    def state(self) -> dict[str, Any]:
        return {"armed": self.armed, "fired": self.fired, "start": self.start, "msec": self.msec}

    def set_state(self, state: dict[str, Any]) -> None:
        self.armed, self.fired = bool(state["armed"]), bool(state["fired"])
        self.start, self.msec = float(state["start"]), int(state["msec"])


class _TimedDecorator(DecoratorNode):
    __slots__ = ("timer",)
    has_timer = True

    def __init__(self, child: TreeNode, *, name: str | None = None, **ports: Any) -> None:
        super().__init__(child, name=name, **ports)
        self.timer = _Timer()

    def _memory(self) -> dict[str, Any]:
        return {"timer": self.timer.state()}

    def _restore_memory(self, memory: dict[str, Any]) -> None:
        self.timer.set_state(memory["timer"])

    def _fire(self) -> None:
        """The timer ran out (called by the tree before a tick)."""
        self.timer.armed = False
        self.timer.fired = True

    def _halt(self) -> None:
        self.timer.cancel()
        self.timer.fired = False
        self._reset_children()


class Timeout(_TimedDecorator):
    """Fails a child that runs for `msec` milliseconds of sim time or more.

    The clock starts at the tick that starts the child. When the deadline
    passes while the child runs, the child is halted and the tree woken (BT.CPP's
    timer); the next tick returns FAILURE without ticking it. Before it, the
    child's status is returned. `msec=0` disables the limit.
    """

    __slots__ = ("_started",)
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
        self._started = False

    def _memory(self) -> dict[str, Any]:
        return {"timer": self.timer.state(), "started": self._started}

    def _restore_memory(self, memory: dict[str, Any]) -> None:
        self.timer.set_state(memory["timer"])
        self._started = bool(memory["started"])

    def _fire(self) -> None:
        super()._fire()
        if self.child.status is RUNNING:
            self.child.halt()
        else:
            self.timer.fired = False  # BT.CPP's timer only acts on a running child

    def _tick(self) -> Status:
        msec = _msec(self, "msec")
        if not self._started:
            self._started = True
            self.timer.fired = False
            if msec > 0:
                self.timer.arm(_clock(self), msec)
        if self.timer.fired:
            self._started = False
            self.timer.fired = False
            return FAILURE
        st = self.child.tick()
        if st is SUCCESS or st is FAILURE:
            self._started = False
            self.timer.cancel()
            self.child.halt()
        return st

    def _halt(self) -> None:
        self._started = False
        super()._halt()


class Delay(_TimedDecorator):
    """Waits `delay_msec` milliseconds of sim time, then ticks its child and returns its status.

    RUNNING while waiting (the first tick always waits; the tree is woken when
    the delay ends) and while the child runs; when the child completes, the
    next tick waits again. Halt resets it.
    """

    __slots__ = ()
    registration_id = "Delay"
    ports = (InputPort("delay_msec", UnsignedInt, description="Tick the child after a few milliseconds"),)

    def __init__(self, child: TreeNode, delay_msec: int | str, *, name: str | None = None) -> None:
        super().__init__(child, name=name, delay_msec=delay_msec)

    def _tick(self) -> Status:
        msec = _msec(self, "delay_msec")
        timer = self.timer
        if not timer.armed and not timer.fired:
            timer.arm(_clock(self), msec)
            return RUNNING
        if not timer.fired:
            return RUNNING
        st = self.child.tick()
        if st is SUCCESS or st is FAILURE or st is SKIPPED:
            timer.fired = False
            self.child.halt()
        return st


class Sleep(StatefulAction):
    """RUNNING until `msec` milliseconds of sim time passed since it started (the tree is woken then), then SUCCESS.

    `msec=0` is SUCCESS at once; a halt cancels the wait.
    """

    __slots__ = ("timer",)
    registration_id = "Sleep"
    ports = (InputPort("msec", UnsignedInt),)
    has_timer = True

    def __init__(self, name: str | None = None, *, ports: Any = None, id: str | None = None) -> None:
        super().__init__(name, ports=ports, id=id)
        self.timer = _Timer()

    def _memory(self) -> dict[str, Any]:
        return {"timer": self.timer.state()}

    def _restore_memory(self, memory: dict[str, Any]) -> None:
        self.timer.set_state(memory["timer"])

    def _fire(self) -> None:
        self.timer.armed = False
        self.timer.fired = True

    def on_start(self) -> Status:
        msec = _msec(self, "msec")
        if msec <= 0:
            return SUCCESS
        self.timer.arm(_clock(self), msec)
        return RUNNING

    def on_running(self) -> Status:
        if self.timer.armed or not self.timer.fired:
            return RUNNING
        self.timer.fired = False
        return SUCCESS

    def on_halted(self) -> None:
        self.timer.cancel()
        self.timer.fired = False


__all__ = ["Delay", "Sleep", "Timeout", "UnsignedInt"]
