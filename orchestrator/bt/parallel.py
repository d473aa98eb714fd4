"""Parallel control nodes with BehaviorTree.CPP 4.10 semantics: Parallel and ParallelAll.

Each docstring opens with the node's status rules. Thresholds are ports
(literal or `{key}`), read on every tick as BTCPP does. A SKIPPED child is
ticked again on the next tick; a node whose children all skipped is SKIPPED.
"""

from __future__ import annotations

from typing import Any

from orchestrator.bt.controls import ControlNode
from orchestrator.bt.core import FAILURE, RUNNING, SKIPPED, SUCCESS, Status, TreeExecutionError, TreeNode
from orchestrator.bt.ports import InputPort


def _threshold(value: int, n: int) -> int:
    return max(n + value + 1, 0) if value < 0 else value


class _ParallelBase(ControlNode):
    __slots__ = ("_done", "_nf", "_ns")

    def __init__(self, *children: TreeNode, name: str | None = None, **ports: Any) -> None:
        super().__init__(*children, name=name, **ports)
        self._done: set[int] = set()
        self._ns = self._nf = 0

    def _memory(self) -> dict[str, Any]:
        return {"completed": sorted(self._done), "successes": self._ns, "failures": self._nf}

    def _restore_memory(self, memory: dict[str, Any]) -> None:
        self._done = {int(i) for i in memory["completed"]}
        self._ns, self._nf = int(memory["successes"]), int(memory["failures"])

    def _halt(self) -> None:
        self._done = set()
        self._ns = self._nf = 0
        self._reset_children()


class Parallel(_ParallelBase):
    """Ticks every child not yet completed, each tick.

    SUCCESS once `success_count` children succeeded (with -1, skipped ones
    count too); FAILURE once `failure_count` failed or success became
    impossible; SKIPPED when every child skipped; else RUNNING. Thresholds
    below 0 count from the number of children (-1: all). On completion or
    halt every child is reset (running ones halted).
    """

    __slots__ = ()
    registration_id = "Parallel"
    # In the order BT.CPP 4.10 writes its model (Groot2, FileLogger2).
    ports = (
        InputPort("failure_count", int, 1, "number of children that need to fail to trigger a FAILURE"),
        InputPort("success_count", int, -1, "number of children that need to succeed to trigger a SUCCESS"),
    )

    def __init__(
        self,
        *children: TreeNode,
        success_count: int | str = -1,
        failure_count: int | str = 1,
        name: str | None = None,
    ) -> None:
        super().__init__(*children, name=name, success_count=success_count, failure_count=failure_count)
        n = len(self.children)
        for port in ("success_count", "failure_count"):
            value = self.literal_input(port)
            if value is not None:
                self._check_literal(port, 0 < _threshold(value, n) <= n, f"{port}={value} does not fit {n} children")

    def _tick(self) -> Status:
        children = self.children
        n = len(children)
        s_raw, f_raw = self._int("success_count"), self._int("failure_count")
        need_s, need_f = _threshold(s_raw, n), _threshold(f_raw, n)
        if n < need_s or n < need_f:
            raise TreeExecutionError(self.path, f"{n} children are fewer than a threshold ({need_s}, {need_f})")
        done = self._done
        skipped = 0
        for i, child in enumerate(children):
            if i not in done:
                st = child.tick()
                if st is SUCCESS:
                    done.add(i)
                    self._ns += 1
                elif st is FAILURE:
                    done.add(i)
                    self._nf += 1
                elif st is SKIPPED:
                    skipped += 1
            if self._ns >= need_s or (s_raw < 0 and self._ns + skipped >= need_s):
                self._halt()
                return SUCCESS
            if n - self._nf < need_s or self._nf == need_f:
                self._halt()
                return FAILURE
        return SKIPPED if skipped == n else RUNNING


class ParallelAll(_ParallelBase):
    """Ticks every child until all completed.

    Then SUCCESS, or FAILURE if at least `max_failures` failed (below 0:
    counted from the number of children); SKIPPED when every child skipped;
    else RUNNING. Completion or halt resets the children.
    """

    __slots__ = ()
    registration_id = "ParallelAll"
    ports = (
        InputPort(
            "max_failures",
            int,
            1,
            "If the number of children returning FAILURE exceeds this value, ParallelAll returns FAILURE",
        ),
    )

    def __init__(self, *children: TreeNode, max_failures: int | str = 1, name: str | None = None) -> None:
        super().__init__(*children, name=name, max_failures=max_failures)

    def _tick(self) -> Status:
        children = self.children
        n = len(children)
        threshold = _threshold(self._int("max_failures"), n)
        if n < threshold:
            raise TreeExecutionError(self.path, f"{n} children are fewer than max_failures ({threshold})")
        done = self._done
        skipped = 0
        for i, child in enumerate(children):
            if i in done:
                continue
            st = child.tick()
            if st is SUCCESS:
                done.add(i)
            elif st is FAILURE:
                done.add(i)
                self._nf += 1
            elif st is SKIPPED:
                skipped += 1
        if skipped == n:
            return SKIPPED
        if skipped + len(done) >= n:
            failed = self._nf >= threshold
            self._halt()
            return FAILURE if failed else SUCCESS
        return RUNNING


__all__ = ["Parallel", "ParallelAll"]
