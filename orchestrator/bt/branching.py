"""Branching control nodes with BehaviorTree.CPP 4.10 semantics: IfThenElse, WhileDoElse, Switch2-6, TryCatch.

Each docstring opens with the node's status rules. They choose which child
runs from a condition child, a blackboard value or a failure; they hold no
loop of their own.
"""

from __future__ import annotations

from typing import Any, ClassVar

from orchestrator.bt.controls import ControlNode
from orchestrator.bt.core import FAILURE, RUNNING, SKIPPED, SUCCESS, Status, TreeExecutionError, TreeNode
from orchestrator.bt.leaves import StatefulAction
from orchestrator.bt.ports import InputPort, Port


def _two_or_three(node: ControlNode) -> None:
    # BT.CPP loads other child counts and fails when the node is ticked; so does this engine (xml.py warns).
    if len(node.children) not in (2, 3):
        raise TreeExecutionError(node.path, f"{node.id} must have either 2 or 3 children, has {len(node.children)}")


class IfThenElse(ControlNode):
    """Ticks the first child (the condition) until it completes, then the second or the third.

    The branch's status is returned (RUNNING while it runs, the branch resumed
    without re-checking the condition); with two children a failed condition
    is FAILURE. Completion or halt resets every child.
    """

    __slots__ = ("_branch",)
    registration_id = "IfThenElse"
    #: BT.CPP checks 2..3 only when ticked (see `_two_or_three`).
    required_children = (2, 3)

    def __init__(self, *children: TreeNode, name: str | None = None) -> None:
        super().__init__(*children, name=name)
        self._branch = 0

    def _memory(self) -> dict[str, Any]:
        return {"branch": self._branch}

    def _restore_memory(self, memory: dict[str, Any]) -> None:
        self._branch = int(memory["branch"])

    def _tick(self) -> Status:
        _two_or_three(self)
        children = self.children
        if self._branch == 0:
            st = children[0].tick()
            if st is RUNNING:
                return RUNNING
            if st is SUCCESS:
                self._branch = 1
            elif st is FAILURE:
                if len(children) < 3:
                    return FAILURE
                self._branch = 2
            else:
                raise TreeExecutionError(self.path, "the condition child was skipped")
        st = children[self._branch].tick()
        if st is RUNNING:
            return RUNNING
        self._branch = 0
        self._reset_children()
        return st

    def _halt(self) -> None:
        self._branch = 0
        self._reset_children()


class WhileDoElse(ControlNode):
    """Ticks the condition child on every tick, then the second child (true) or the third (false).

    The chosen branch's status is returned; the other branch is halted when
    the condition changes; with two children a false condition is FAILURE.
    Completion or halt resets every child.
    """

    __slots__ = ()
    registration_id = "WhileDoElse"
    required_children = (2, 3)

    def _tick(self) -> Status:
        _two_or_three(self)
        children = self.children
        first = children[0]
        if isinstance(first, StatefulAction) and first.status in (SUCCESS, FAILURE):
            # BT.CPP does not reset the condition while a branch runs, and a completed stateful
            # action ticked again returns its last status without running (a Condition re-checks).
            cond = first.status
        else:
            cond = first.tick()
        if cond is RUNNING:
            return RUNNING
        st: Status
        if cond is SUCCESS:
            if len(children) == 3 and children[2].status is not Status.IDLE:
                children[2].halt()
            st = children[1].tick()
        elif cond is FAILURE:
            if len(children) == 3:
                if children[1].status is not Status.IDLE:
                    children[1].halt()
                st = children[2].tick()
            else:
                st = FAILURE
        else:
            raise TreeExecutionError(self.path, "the condition child was skipped")
        if st is RUNNING:
            return RUNNING
        self._reset_children()
        return st


def _same(variable: str, case: str, enums: dict[str, int]) -> bool:
    """BT.CPP's CheckStringEquality: equal strings, or both read as the same enum or number."""
    if variable == case:
        return True

    def number(text: str) -> float | None:
        if text in enums:
            return float(enums[text])
        try:
            return float(text)
        except ValueError:
            return None

    a, b = number(variable), number(case)
    return a is not None and b is not None and a == b


class _Switch(ControlNode):
    """Ticks the child whose `case_N` equals `variable`, else the last (default) child.

    The child's status is returned; a running child of another case is halted
    when the variable changes. Completion resets every child.
    """

    __slots__ = ("_running",)
    cases: ClassVar[int] = 0

    def __init__(self, *children: TreeNode, name: str | None = None, **ports: Any) -> None:
        super().__init__(*children, name=name, **ports)
        self._running = -1

    def _memory(self) -> dict[str, Any]:
        return {"running": self._running}

    def _restore_memory(self, memory: dict[str, Any]) -> None:
        self._running = int(memory["running"])

    def _value(self, port: str) -> str | None:
        try:
            value = self.get_input(port)
        except TreeExecutionError:
            return None
        if isinstance(value, bool):
            return "true" if value else "false"
        if isinstance(value, float) and value.is_integer():
            return str(int(value))
        return None if value is None else str(value)

    def _tick(self) -> Status:
        match = self.cases
        variable = self._value("variable")
        if variable is not None:
            enums = self.tree.enums if self.tree is not None else {}
            for index in range(self.cases):
                case = self._value(f"case_{index + 1}")
                if case is not None and _same(variable, case, enums):
                    match = index
                    break
        if self._running not in (-1, match):
            self.children[self._running].halt()
        st = self.children[match].tick()
        if st is SKIPPED:
            self._running = -1
        elif st is RUNNING:
            self._running = match
        else:
            self._reset_children()
            self._running = -1
        return st

    def _halt(self) -> None:
        self._running = -1
        self._reset_children()


#: The order in which BT.CPP 4.10 writes a SwitchN's ports in its model (its hash map's), kept for byte-equal logs.
_SWITCH_ORDER = {2: (2, 1), 3: (3, 2, 1), 4: (4, 3, 2, 1), 5: (5, 4, 3, 2, 1), 6: (5, 4, 6, 3, 2, 1)}


def _switch_ports(cases: int) -> tuple[Port, ...]:
    return tuple(InputPort(f"case_{i}", default=None) for i in _SWITCH_ORDER[cases]) + (InputPort("variable"),)


def _make_switch(cases: int) -> type[_Switch]:
    cls = type(
        f"Switch{cases}",
        (_Switch,),
        {
            "__slots__": (),
            "__doc__": _Switch.__doc__,
            "__module__": __name__,
            "registration_id": f"Switch{cases}",
            "cases": cases,
            "ports": _switch_ports(cases),
            "min_children": cases + 1,
            "max_children": cases + 1,
        },
    )
    return cls


Switch2, Switch3, Switch4, Switch5, Switch6 = (_make_switch(n) for n in range(2, 7))


class TryCatch(ControlNode):
    """Runs all children but the last as a Sequence (the try block); on a failure, the last (catch) child.

    SUCCESS when the try block succeeds (SKIPPED if all of it was skipped);
    after a failure the catch child runs, and when it completes (either way)
    the node is FAILURE; RUNNING while a child runs. With `catch_on_halt`, a
    halt during the try block ticks the catch child once first.
    """

    __slots__ = ("_in_catch", "_index", "_skipped")
    registration_id = "TryCatch"
    min_children = 2
    ports = (
        InputPort(
            "catch_on_halt",
            bool,
            False,
            "If true, execute the catch child when the node is halted during the try-block",
        ),
    )

    def __init__(self, *children: TreeNode, catch_on_halt: bool | str = False, name: str | None = None) -> None:
        super().__init__(*children, name=name, catch_on_halt=catch_on_halt)
        self._index = self._skipped = 0
        self._in_catch = False

    def _memory(self) -> dict[str, Any]:
        return {"index": self._index, "skipped": self._skipped, "in_catch": self._in_catch}

    def _restore_memory(self, memory: dict[str, Any]) -> None:
        self._index, self._skipped = int(memory["index"]), int(memory["skipped"])
        self._in_catch = bool(memory["in_catch"])

    def _tick(self) -> Status:
        children = self.children
        tries = len(children) - 1
        if self.status is not RUNNING:
            self._skipped = 0
            self._in_catch = False
        while True:
            if self._in_catch:
                st = children[-1].tick()
                if st is RUNNING:
                    return RUNNING
                self._reset_children()
                self._index = 0
                self._in_catch = False
                return FAILURE
            while self._index < tries:
                st = children[self._index].tick()
                if st is RUNNING:
                    return RUNNING
                if st is FAILURE:
                    self._reset_children()
                    self._index = 0
                    self._in_catch = True
                    break
                if st is SKIPPED:
                    self._skipped += 1
                self._index += 1
            else:
                all_skipped = self._skipped == tries
                self._reset_children()
                self._index = self._skipped = 0
                return SKIPPED if all_skipped else SUCCESS

    def _halt(self) -> None:
        children = self.children
        if self.get_input("catch_on_halt") and not self._in_catch and self.status is RUNNING:
            for child in children[:-1]:
                if child.status is not Status.IDLE:
                    child.halt()
            if children[-1].tick() is RUNNING:
                children[-1].halt()
        self._index = self._skipped = 0
        self._in_catch = False
        self._reset_children()


__all__ = ["IfThenElse", "Switch2", "Switch3", "Switch4", "Switch5", "Switch6", "TryCatch", "WhileDoElse"]
