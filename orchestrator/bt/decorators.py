"""Decorator nodes (one child) with BehaviorTree.CPP v4 semantics.

Each docstring opens with the node's status rules. Timeout reads time only
from the tree's injected clock (seconds of sim time), never the wall clock.
Every decorator resets its child when the child completes.
"""

from __future__ import annotations

from orchestrator.bt.controls import ControlNode
from orchestrator.bt.core import FAILURE, RUNNING, SUCCESS, Status, TreeDefinitionError, TreeExecutionError, TreeNode
from orchestrator.bt.ports import InputPort


class DecoratorNode(ControlNode):
    """Base of nodes with exactly one child."""

    __slots__ = ("child",)
    kind = "Decorator"
    min_children = max_children = 1

    def __init__(self, child: TreeNode, *, name: str | None = None) -> None:
        super().__init__(child, name=name)
        self.child = child


class Inverter(DecoratorNode):
    """SUCCESS when the child fails, FAILURE when it succeeds, RUNNING while it runs."""

    __slots__ = ()
    registration_id = "Inverter"

    def _tick(self) -> Status:
        st = self.child.tick()
        if st is RUNNING:
            return RUNNING
        self.child.halt()
        return FAILURE if st is SUCCESS else SUCCESS


class ForceSuccess(DecoratorNode):
    """SUCCESS when the child completes (either way); RUNNING while it runs."""

    __slots__ = ()
    registration_id = "ForceSuccess"

    def _tick(self) -> Status:
        if self.child.tick() is RUNNING:
            return RUNNING
        self.child.halt()
        return SUCCESS


class ForceFailure(DecoratorNode):
    """FAILURE when the child completes (either way); RUNNING while it runs."""

    __slots__ = ()
    registration_id = "ForceFailure"

    def _tick(self) -> Status:
        if self.child.tick() is RUNNING:
            return RUNNING
        self.child.halt()
        return FAILURE


class KeepRunningUntilFailure(DecoratorNode):
    """RUNNING while the child runs or succeeds (a success restarts it); FAILURE when it fails."""

    __slots__ = ()
    registration_id = "KeepRunningUntilFailure"

    def _tick(self) -> Status:
        st = self.child.tick()
        if st is RUNNING:
            return RUNNING
        self.child.halt()
        return FAILURE if st is FAILURE else RUNNING


class RetryUntilSuccessful(DecoratorNode):
    """Re-ticks a failing child, up to `num_attempts` tries (-1: forever).

    SUCCESS when the child succeeds; FAILURE after `num_attempts` failures;
    RUNNING while the child runs. Failures that return at once are retried
    within the same tick. Completion or halt resets the attempt count.
    """

    __slots__ = ("_limit", "_tries", "num_attempts")
    registration_id = "RetryUntilSuccessful"
    ports = (InputPort("num_attempts", int, description="tries before FAILURE (-1: forever)"),)
    blackboard_ports = frozenset({"num_attempts"})

    def __init__(self, child: TreeNode, num_attempts: int | str, *, name: str | None = None) -> None:
        super().__init__(child, name=name)
        if isinstance(num_attempts, int) and num_attempts < -1:
            raise TreeDefinitionError(f"RetryUntilSuccessful {self.name!r}: num_attempts must be >= -1")
        self.num_attempts = num_attempts
        self._tries = 0
        self._limit: int | None = None

    def _tick(self) -> Status:
        child = self.child
        if self._limit is None:  # a fresh start: read a {key} count now, as BTCPP does
            self._limit = self._count("num_attempts")
        limit = self._limit
        while limit == -1 or self._tries < limit:
            st = child.tick()
            if st is RUNNING:
                return RUNNING
            child.halt()
            if st is SUCCESS:
                self._tries = 0
                self._limit = None
                return SUCCESS
            self._tries += 1
        self._tries = 0
        self._limit = None
        return FAILURE

    def _halt(self) -> None:
        self._tries = 0
        self._limit = None
        self._reset_children()


class Repeat(DecoratorNode):
    """Re-ticks a succeeding child `num_cycles` times (-1: forever).

    SUCCESS after `num_cycles` successes; FAILURE as soon as the child fails;
    RUNNING while the child runs. Successes that return at once are repeated
    within the same tick. Completion or halt resets the cycle count.
    """

    __slots__ = ("_cycles", "num_cycles")
    registration_id = "Repeat"
    ports = (InputPort("num_cycles", int, description="successes before SUCCESS (-1: forever)"),)

    def __init__(self, child: TreeNode, num_cycles: int, *, name: str | None = None) -> None:
        super().__init__(child, name=name)
        if num_cycles < -1:
            raise TreeDefinitionError(f"Repeat {self.name!r}: num_cycles must be >= -1")
        self.num_cycles = num_cycles
        self._cycles = 0

    def _tick(self) -> Status:
        child = self.child
        limit = self.num_cycles
        while limit == -1 or self._cycles < limit:
            st = child.tick()
            if st is RUNNING:
                return RUNNING
            child.halt()
            if st is FAILURE:
                self._cycles = 0
                return FAILURE
            self._cycles += 1
        self._cycles = 0
        return SUCCESS

    def _halt(self) -> None:
        self._cycles = 0
        self._reset_children()


class Timeout(DecoratorNode):
    """Fails a child that runs for `msec` milliseconds of sim time or more.

    The clock starts at the tick that starts the child. A tick at or past the
    deadline halts the child and returns FAILURE without ticking it; before
    it, the child's status is returned. `msec=0` disables the limit.
    """

    __slots__ = ("_start", "msec")
    registration_id = "Timeout"
    ports = (InputPort("msec", int, description="limit in milliseconds of sim time"),)

    def __init__(self, child: TreeNode, msec: int, *, name: str | None = None) -> None:
        super().__init__(child, name=name)
        if msec < 0:
            raise TreeDefinitionError(f"Timeout {self.name!r}: msec must be >= 0")
        self.msec = msec
        self._start = 0.0

    def _tick(self) -> Status:
        clock = self.tree.clock if self.tree is not None else None
        if clock is None:
            raise TreeExecutionError(self.path, "Timeout needs a clock: pass clock= to the Tree")
        now = clock()
        if self.status is not RUNNING:
            self._start = now
        elif self.msec and (now - self._start) * 1000.0 >= self.msec:
            self.child.halt()
            return FAILURE
        st = self.child.tick()
        if st is not RUNNING:
            self.child.halt()
        return st
