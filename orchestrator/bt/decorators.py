"""Decorator nodes (one child) with BehaviorTree.CPP 4.10 semantics.

Each docstring opens with the node's status rules. Every decorator resets its
child when the child completes; a SKIPPED child makes the decorator SKIPPED
unless said otherwise. Time-based decorators (Timeout, Delay) are in timing.py,
script and blackboard ones in blackboard_nodes.py.
"""

from __future__ import annotations

from typing import Any

from orchestrator.bt.controls import ControlNode
from orchestrator.bt.core import FAILURE, IDLE, RUNNING, SKIPPED, SUCCESS, Status, TreeNode
from orchestrator.bt.ports import InputPort


class DecoratorNode(ControlNode):
    """Base of nodes with exactly one child."""

    __slots__ = ("child",)
    kind = "Decorator"
    min_children = max_children = 1

    def __init__(self, child: TreeNode, *, name: str | None = None, **ports: Any) -> None:
        super().__init__(child, name=name, **ports)
        self.child = child


class Inverter(DecoratorNode):
    """SUCCESS when the child fails, FAILURE when it succeeds, RUNNING while it runs."""

    __slots__ = ()
    registration_id = "Inverter"

    def _tick(self) -> Status:
        st = self.child.tick()
        if st is RUNNING or st is SKIPPED:
            return st
        self.child.halt()
        return FAILURE if st is SUCCESS else SUCCESS


class ForceSuccess(DecoratorNode):
    """SUCCESS when the child completes (either way); RUNNING while it runs."""

    __slots__ = ()
    registration_id = "ForceSuccess"

    def _tick(self) -> Status:
        st = self.child.tick()
        if st is RUNNING or st is SKIPPED:
            return st
        self.child.halt()
        return SUCCESS


class ForceFailure(DecoratorNode):
    """FAILURE when the child completes (either way); RUNNING while it runs."""

    __slots__ = ()
    registration_id = "ForceFailure"

    def _tick(self) -> Status:
        st = self.child.tick()
        if st is RUNNING or st is SKIPPED:
            return st
        self.child.halt()
        return FAILURE


class KeepRunningUntilFailure(DecoratorNode):
    """RUNNING while the child runs or succeeds (a success restarts it); FAILURE when it fails."""

    __slots__ = ()
    registration_id = "KeepRunningUntilFailure"

    def _tick(self) -> Status:
        st = self.child.tick()
        if st is RUNNING or st is SKIPPED:
            return RUNNING
        self.child.halt()
        return FAILURE if st is FAILURE else RUNNING


class _CountingDecorator(DecoratorNode):
    __slots__ = ("_count",)

    def __init__(self, child: TreeNode, *, name: str | None = None, **ports: Any) -> None:
        super().__init__(child, name=name, **ports)
        self._count = 0

    def _memory(self) -> dict[str, Any]:
        return {"count": self._count}

    def _restore_memory(self, memory: dict[str, Any]) -> None:
        self._count = int(memory["count"])

    def _halt(self) -> None:
        self._count = 0
        self._reset_children()


class RetryUntilSuccessful(_CountingDecorator):
    """Re-ticks a failing child, up to `num_attempts` tries (-1: forever).

    SUCCESS when the child succeeds; FAILURE after `num_attempts` failures;
    RUNNING while the child runs, and after a failure that returned at once
    while tries remain (the tree is woken and ticks again, as in BTCPP).
    `num_attempts` is read on every tick and after each failure.
    Completion or halt resets the attempt count.
    """

    __slots__ = ()
    registration_id = "RetryUntilSuccessful"
    ports = (
        InputPort(
            "num_attempts",
            int,
            description="Execute again a failing child up to N times. Use -1 to create an infinite loop.",
        ),
    )

    def __init__(self, child: TreeNode, num_attempts: int | str, *, name: str | None = None) -> None:
        super().__init__(child, name=name, num_attempts=num_attempts)
        value = self.literal_input("num_attempts")
        self._check_literal("num_attempts", value is None or value >= -1, "num_attempts must be >= -1")

    def _tick(self) -> Status:
        child = self.child
        limit = self._int("num_attempts")
        while limit == -1 or self._count < limit:
            fresh = child.status is not RUNNING
            st = child.tick()
            if st is RUNNING:
                return RUNNING
            if st is SKIPPED:
                child.halt()
                return SKIPPED
            child.halt()
            if st is SUCCESS:
                self._count = 0
                return SUCCESS
            self._count += 1
            limit = self._int("num_attempts")
            if fresh and (limit == -1 or self._count < limit):
                self._wake_up()
                return RUNNING
        self._count = 0
        return FAILURE


class Repeat(_CountingDecorator):
    """Re-ticks a succeeding child `num_cycles` times (-1: forever).

    SUCCESS after `num_cycles` successes; FAILURE as soon as the child fails;
    RUNNING while the child runs, and after a success that returned at once
    while cycles remain (the tree is woken and ticks again, as in BTCPP).
    Completion or halt resets the cycle count.
    """

    __slots__ = ()
    registration_id = "Repeat"
    ports = (
        InputPort(
            "num_cycles", int, description="Repeat a successful child up to N times. Use -1 to create an infinite loop."
        ),
    )

    def __init__(self, child: TreeNode, num_cycles: int | str, *, name: str | None = None) -> None:
        super().__init__(child, name=name, num_cycles=num_cycles)
        value = self.literal_input("num_cycles")
        self._check_literal("num_cycles", value is None or value >= -1, "num_cycles must be >= -1")

    def _tick(self) -> Status:
        child = self.child
        limit = self._int("num_cycles")
        while limit == -1 or self._count < limit:
            fresh = child.status is not RUNNING
            st = child.tick()
            if st is RUNNING:
                return RUNNING
            if st is SKIPPED:
                child.halt()
                return SKIPPED
            child.halt()
            if st is FAILURE:
                self._count = 0
                return FAILURE
            self._count += 1
            if fresh and (limit == -1 or self._count < limit):
                self._wake_up()
                return RUNNING
        self._count = 0
        return SUCCESS


class RunOnce(DecoratorNode):
    """Ticks its child until it completes once; afterwards SKIPPED (`then_skip`, default) or that same status.

    RUNNING while the child runs. The memory of having run survives halts
    (as in BTCPP): only a fresh tree runs the child again.
    """

    __slots__ = ("_done", "_result")
    registration_id = "RunOnce"
    ports = (
        InputPort(
            "then_skip",
            bool,
            True,
            "If true, skip after the first execution, otherwise return the same NodeStatus returned once by the child.",
        ),
    )

    def __init__(self, child: TreeNode, *, then_skip: bool | str = True, name: str | None = None) -> None:
        super().__init__(child, name=name, then_skip=then_skip)
        self._done = False
        self._result = IDLE

    def _memory(self) -> dict[str, Any]:
        return {"done": self._done, "result": self._result.name}

    def _restore_memory(self, memory: dict[str, Any]) -> None:
        self._done, self._result = bool(memory["done"]), Status[memory["result"]]

    def _tick(self) -> Status:
        if self._done:
            return SKIPPED if self.get_input("then_skip") else self._result
        st = self.child.tick()
        if st is SUCCESS or st is FAILURE:
            self._done = True
            self._result = st
            self.child.halt()
        return st


__all__ = [
    "DecoratorNode",
    "ForceFailure",
    "ForceSuccess",
    "Inverter",
    "KeepRunningUntilFailure",
    "Repeat",
    "RetryUntilSuccessful",
    "RunOnce",
]
