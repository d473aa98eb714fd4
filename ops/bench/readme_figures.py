"""Rewrite the README's figures table from benchmark output, so nobody types figures by hand.

Reads the output of `make bench` (figure lines, `figures.py`; `== ops/bench/x.py` headers name
the script) and rewrites the table between the README's `<!-- figures:begin -->` and
`<!-- figures:end -->` markers: one row per figure, merged by name with the rows already there,
so a partial run (`make bench BENCHES=ops/bench/eventstore.py`) updates its own rows and keeps
the others. It measures nothing itself.
Usage: python ops/bench/readme_figures.py OUTPUT.txt [README.md]
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from figures import Figure, parse

BEGIN = "<!-- figures:begin -->"
END = "<!-- figures:end -->"
HEADER = "| figure | value | note | target | status | from |\n|---|---|---|---|---|---|"
_ROW = re.compile(
    r"^\| `(?P<name>[^`]+)` \| (?P<value>[^|]*) \| (?P<note>[^|]*) \| (?P<target>[^|]*) \| (?P<status>[^|]*) \| (?P<source>[^|]*) \|$"
)


def figures_of(output: str) -> list[tuple[Figure, str]]:
    """(figure, script) for every figure line of a `make bench` output, in order."""
    source = ""
    found: list[tuple[Figure, str]] = []
    for line in output.splitlines():
        if line.startswith("== "):
            source = Path(line[3:].strip()).name
            continue
        parsed = parse(line)
        if parsed is not None:
            found.append((parsed, source))
    return found


def _cell(text: str) -> str:
    return text.replace("|", "\\|").strip() or "—"


def row(figure: Figure, source: str) -> str:
    value = f"{figure.value} {figure.unit}".strip()
    status = {"met": "met", "missed": "**missed**"}.get(figure.status, "—")
    return (
        f"| `{figure.name}` | {_cell(value)} | {_cell(figure.note)} | {_cell(figure.target)} | {status} | "
        f"{_cell(source)} |"
    )


def rewrite(readme: str, output: str) -> str:
    """`readme` with its figures table rewritten from `output` (merged by figure name)."""
    if BEGIN not in readme or END not in readme:
        raise SystemExit(f"README has no {BEGIN} ... {END} markers")
    head, rest = readme.split(BEGIN, 1)
    table, tail = rest.split(END, 1)
    rows: dict[str, str] = {}
    for line in table.strip().splitlines():
        m = _ROW.match(line.strip())
        if m:
            rows[m["name"]] = line.strip()
    for figure, source in figures_of(output):
        rows[figure.name] = row(figure, source)
    body = "\n".join(rows[name] for name in rows)
    return f"{head}{BEGIN}\n{HEADER}\n{body}\n{END}{tail}"


def main(argv: list[str]) -> int:
    if not argv or len(argv) > 2:
        print(__doc__.strip().splitlines()[-1], file=sys.stderr)
        return 2
    output = Path(argv[0]).read_text(encoding="utf-8")
    readme_path = Path(argv[1] if len(argv) > 1 else "README.md")
    updated = rewrite(readme_path.read_text(encoding="utf-8"), output)
    readme_path.write_text(updated, encoding="utf-8")
    print(f"{readme_path}: figures table rewritten from {argv[0]} ({len(figures_of(output))} figures)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
