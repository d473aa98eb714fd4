"""One line per benchmark figure, with its target and whether it was met; and the parser of those lines.

A figure line is `name: value unit`, optionally followed by `  (note)` and by
`  [target >= X unit: met|missed]`. Benchmarks print them with `figure()`;
`readme_figures.py` reads them back (from `make bench`'s output) into the README's table.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

_LINE = re.compile(
    r"^(?P<name>[A-Za-z0-9_.\-]+): (?P<value>[-+0-9.,]+|inf|nan) (?P<unit>[^(\[]*?)"
    r"(?:  \((?P<note>[^)]*)\))?(?:  \[target (?P<op>[<>]=) (?P<target>[-+0-9.,]+) ?(?P<tunit>[^:]*): (?P<status>met|missed)\])?$"
)


@dataclass(frozen=True)
class Figure:
    name: str
    value: str
    unit: str
    note: str = ""
    target: str = ""
    status: str = ""


def _fmt(value: float) -> str:
    if isinstance(value, int):
        return f"{value:,}"
    if value != value or abs(value) == float("inf"):
        return str(value)
    if abs(value) >= 1000:
        return f"{value:,.0f}"
    if abs(value) >= 10:
        return f"{value:.1f}"
    return f"{value:.3g}" if abs(value) < 1 else f"{value:.2f}"


def figure(
    name: str,
    value: float,
    unit: str,
    *,
    note: str = "",
    at_least: float | None = None,
    at_most: float | None = None,
    target_unit: str | None = None,
    compare: float | None = None,
) -> bool | None:
    """Print one figure line; with a target, whether it was met (`compare` is checked instead of
    `value` when the target is on a derived number, e.g. a ratio to a peer)."""
    line = f"{name}: {_fmt(value)} {unit}"
    if note:
        line += f"  ({note})"
    met: bool | None = None
    if at_least is not None or at_most is not None:
        checked = value if compare is None else compare
        if at_least is not None:
            met, op, bound = checked >= at_least, ">=", at_least
        else:
            assert at_most is not None
            met, op, bound = checked <= at_most, "<=", at_most
        tunit = unit if target_unit is None else target_unit
        line += f"  [target {op} {_fmt(bound)} {tunit}: {'met' if met else 'missed'}]"
    print(line, flush=True)
    return met


def parse(line: str) -> Figure | None:
    """The figure of a printed line, or None for anything else (comments, logs)."""
    m = _LINE.match(line.rstrip("\n"))
    if m is None:
        return None
    target = f"{m['op']} {m['target']} {m['tunit']}".strip() if m["op"] else ""
    return Figure(m["name"], m["value"], m["unit"].strip(), m["note"] or "", target, m["status"] or "")
