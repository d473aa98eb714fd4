"""Scripted leaves for tests: nodes that return a given sequence of statuses.

Shipped with the package so any area's tests can build tiny trees and assert
every node's status after each tick. Not for production trees.
"""

from __future__ import annotations

from collections.abc import Iterable

from orchestrator.bt.core import FAILURE, RUNNING, SUCCESS, Status, TreeDefinitionError
from orchestrator.bt.leaves import Condition, StatefulAction

_BY_LETTER = {"R": RUNNING, "S": SUCCESS, "F": FAILURE}


def _script(statuses: Iterable[Status] | str) -> list[Status]:
    if isinstance(statuses, str):
        try:
            return [_BY_LETTER[c] for c in statuses.replace(" ", "")]
        except KeyError as exc:
            raise TreeDefinitionError(f"script letter {exc.args[0]!r} is not R, S or F") from None
    out = list(statuses)
    for st in out:
        if st not in (RUNNING, SUCCESS, FAILURE):
            raise TreeDefinitionError(f"script status {st!r} is not RUNNING, SUCCESS or FAILURE")
    return out


class ScriptedAction(StatefulAction):
    """Returns the next status of its script at each tick; the last one repeats.

    `script` is a sequence of Status or a string of letters "RRS" (R, S, F).
    Counts `starts`, `ticks` and `halts` (on_halted calls) for assertions.
    """

    __slots__ = ("_pos", "halts", "script", "starts", "ticks")
    registration_id = "ScriptedAction"

    def __init__(self, name: str | None = None, script: Iterable[Status] | str = "S") -> None:
        super().__init__(name)
        self.script = _script(script)
        if not self.script:
            raise TreeDefinitionError("a ScriptedAction needs at least one status")
        self.ticks = self.starts = self.halts = self._pos = 0

    def _next(self) -> Status:
        self.ticks += 1
        st = self.script[min(self._pos, len(self.script) - 1)]
        self._pos += 1
        return st

    def on_start(self) -> Status:
        self.starts += 1
        return self._next()

    def on_running(self) -> Status:
        return self._next()

    def on_halted(self) -> None:
        self.halts += 1

    def _memory(self) -> dict[str, int]:
        return {"pos": self._pos, "ticks": self.ticks, "starts": self.starts, "halts": self.halts}

    def _restore_memory(self, memory: dict) -> None:
        self._pos, self.ticks = int(memory["pos"]), int(memory["ticks"])
        self.starts, self.halts = int(memory["starts"]), int(memory["halts"])


class ScriptedCondition(Condition):
    """Returns SUCCESS/FAILURE from its script at each tick ("SSF"); the last one repeats."""

    __slots__ = ("script", "ticks")
    registration_id = "ScriptedCondition"

    def __init__(self, name: str | None = None, script: Iterable[Status] | str = "S") -> None:
        super().__init__(name)
        self.script = _script(script)
        if not self.script or RUNNING in self.script:
            raise TreeDefinitionError("a ScriptedCondition needs SUCCESS/FAILURE statuses only")
        self.ticks = 0

    def check(self) -> Status:
        st = self.script[min(self.ticks, len(self.script) - 1)]
        self.ticks += 1
        return st

    def _memory(self) -> dict[str, int]:
        return {"ticks": self.ticks}

    def _restore_memory(self, memory: dict) -> None:
        self.ticks = int(memory["ticks"])


class ManualClock:
    """A settable sim clock for tests: call it for the time, `advance(dt)` to move it."""

    def __init__(self, start: float = 0.0) -> None:
        self.now = start

    def __call__(self) -> float:
        return self.now

    def advance(self, seconds: float) -> None:
        self.now += seconds
