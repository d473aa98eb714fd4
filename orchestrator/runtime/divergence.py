"""How a re-derived decision differs from the recorded one: the first divergence, with both payloads.

Shared by the fold (takeover, `orchestrator.runtime.fold`) and replay. Payloads are
compared as JSON values without their wall-clock and machine fields.
"""

from __future__ import annotations

from dataclasses import dataclass

_SHOWN = 300  # characters of a payload value shown in a diff
#: Payload fields that hold wall-clock readings; never part of a comparison.
WALL_CLOCK_FIELDS = frozenset({"wall_time"})
#: Payload fields that describe the machine a run happened on (numeric stack): kept in the log
#: and its exports, never compared when a re-run is checked against a log.
MACHINE_FIELDS = frozenset({"numerics"})


_SCALARS = frozenset({str, int, float, bool, type(None)})
_LEFT_OUT = WALL_CLOCK_FIELDS | MACHINE_FIELDS


def plain(value):
    """`value` as JSON would give it back: tuples become lists, all the way down."""
    if type(value) in _SCALARS:  # most values: no isinstance chain, no recursion
        return value
    if isinstance(value, (tuple, list)):
        return [v if type(v) in _SCALARS else plain(v) for v in value]
    if isinstance(value, dict):
        return {k: v if type(v) in _SCALARS else plain(v) for k, v in value.items()}
    return value


def comparable(payload: dict) -> dict:
    """A payload without its wall-clock fields, as JSON values."""
    return {k: v if type(v) in _SCALARS else plain(v) for k, v in payload.items() if k not in _LEFT_OUT}


@dataclass(frozen=True)
class Divergence:
    """The first decision the replay made differently from the log.

    `position` is the recorded event's (None when the replay decided more than the
    log records, after `after_position`); `actual_*` are None when it decided less.
    """

    mission_id: str
    position: int | None
    after_position: int
    stream_id: str
    expected_type: str | None
    actual_type: str | None
    expected: dict | None
    actual: dict | None
    expected_sim_time: float | None = None
    actual_sim_time: float | None = None
    note: str = ""

    def differences(self) -> list[str]:
        """One line per differing field (or the whole payloads when the event types differ)."""
        if self.expected is None or self.actual is None or self.expected_type != self.actual_type:
            return [f"  expected: {_short(self.expected)}", f"  actual:   {_short(self.actual)}"]
        lines = []
        if self.expected_sim_time != self.actual_sim_time:
            lines.append(f"  sim_time: expected {self.expected_sim_time!r}, actual {self.actual_sim_time!r}")
        for key in sorted(set(self.expected) | set(self.actual)):
            exp, act = self.expected.get(key, "<absent>"), self.actual.get(key, "<absent>")
            if exp != act:
                lines.append(f"  {key}: expected {_short(exp)}, actual {_short(act)}")
        return lines

    def describe(self) -> str:
        where = (
            f"position {self.position}"
            if self.position is not None
            else f"after position {self.after_position} (end of the recorded mission)"
        )
        head = (
            f"mission {self.mission_id}: first divergence at {where} ({self.stream_id}): "
            f"expected {self.expected_type or 'nothing'}, replay gave {self.actual_type or 'nothing'}"
        )
        return "\n".join([head, *([f"  {self.note}"] if self.note else []), *self.differences()])


def _short(value) -> str:
    text = repr(value)
    return text if len(text) <= _SHOWN else text[: _SHOWN - 3] + "..."


__all__ = ["MACHINE_FIELDS", "WALL_CLOCK_FIELDS", "Divergence", "comparable", "plain"]
