"""The figure lines benchmarks print and the README table rewritten from them (no benchmark runs here)."""

from __future__ import annotations

import contextlib
import io
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "ops" / "bench"))
from figures import figure, parse
from readme_figures import BEGIN, END, rewrite


def _printed(*calls) -> list[str]:
    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        results = [figure(*args, **kwargs) for args, kwargs in calls]
    return [*buffer.getvalue().splitlines(), *map(str, results)]


def test_a_figure_line_carries_its_target_and_verdict_and_parses_back() -> None:
    lines = _printed(
        (
            ("sqlite_read_all_into_events", 123456.7, "events/s"),
            {"note": "44% of raw", "at_least": 0.9, "compare": 0.44, "target_unit": "of raw"},
        ),
        (("listing_1_latency", 0.12, "ms"), {"at_most": 10}),
        (("speedup", 5.0, "x"), {}),
        (("completed", 1234, "of 1,250"), {}),
    )
    assert lines[:4] == [
        "sqlite_read_all_into_events: 123,457 events/s  (44% of raw)  [target >= 0.9 of raw: missed]",
        "listing_1_latency: 0.12 ms  [target <= 10 ms: met]",
        "speedup: 5.00 x",
        "completed: 1,234 of 1,250",  # a count prints as one
    ]
    assert lines[4:] == ["False", "True", "None", "None"]
    first = parse(lines[0])
    assert (first.name, first.value, first.unit, first.note, first.target, first.status) == (
        "sqlite_read_all_into_events",
        "123,457",
        "events/s",
        "44% of raw",
        ">= 0.9 of raw",
        "missed",
    )
    assert parse("# a comment") is None and parse("2026-12-16 [info] schema.upgraded") is None


def test_the_readme_table_is_rewritten_between_its_markers_and_merged_by_name() -> None:
    readme = f"intro\n{BEGIN}\n| old |\n{END}\noutro\n"
    first_run = "== ops/bench/eventstore.py\na: 1.00 x  [target >= 2.00 x: missed]\nnoise\n== ops/bench/knowledge.py\nb: 3.00 ms\n"
    once = rewrite(readme, first_run)
    assert once.startswith("intro\n") and once.endswith(f"{END}\noutro\n")
    assert "| `a` | 1.00 x | — | >= 2.00 x | **missed** | eventstore.py |" in once
    assert "| `b` | 3.00 ms | — | — | — | knowledge.py |" in once
    twice = rewrite(once, "== ops/bench/eventstore.py\na: 2.50 x  [target >= 2.00 x: met]\n")
    assert "| `a` | 2.50 x | — | >= 2.00 x | met | eventstore.py |" in twice
    assert "| `b` | 3.00 ms |" in twice, "a partial run keeps the other benchmarks' rows"
    with pytest.raises(SystemExit, match="markers"):
        rewrite("no table here", first_run)
