"""The golden logs of the paper's case studies: record a run, load a file into a store, compare line by line.

A golden file is `amrorch events export --zero-wall-clock` of a fresh run of the case
(orchestrator.logfile): line n is log position n. Regenerate with REGENERATE.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from pathlib import Path

from orchestrator.fmath import stack_difference
from orchestrator.logfile import KEYS, export_lines, import_lines, read_log_file
from orchestrator.runtime.cases import CaseStudy, case_4_1, case_4_2, run_case
from orchestrator.runtime.divergence import MACHINE_FIELDS, WALL_CLOCK_FIELDS
from orchestrator.store import EventStore, open_store

GOLDEN_DIR = Path(__file__).resolve().parent
CASES: dict[str, Callable[[], CaseStudy]] = {"case_4_1": case_4_1, "case_4_2": case_4_2}
REGENERATE = "python -m tests.golden.regenerate"


def golden_path(name: str) -> Path:
    return GOLDEN_DIR / f"{name}.jsonl"


def golden_lines(path: Path) -> list[str]:
    return path.read_text(encoding="utf-8").splitlines()


def record(name: str, directory: Path) -> list[str]:
    """Run case `name` now, on a fresh SQLite log in `directory`, and export it as golden lines."""
    with open_store(f"sqlite:///{directory / (name + '.db')}") as store:
        run_case(CASES[name](), store)
        return list(export_lines(store.read_all(decode=False), zero_wall_clock=True))


def load_golden(path: Path, url: str) -> EventStore:
    """A store at `url` (empty) holding the log of the file at `path`; the caller closes it."""
    lines = read_log_file(str(path))
    store = open_store(url)
    try:
        import_lines(store, lines, str(path))
    except BaseException:
        store.close()
        raise
    return store


def first_difference(golden: Sequence[str], actual: Sequence[str], source: str) -> str | None:
    """`source:line: what differs` for the first line where `actual` departs from `golden`, else None.

    Wall-clock and machine payload fields are not compared; the message names the field
    (`payload.strategy`, `sim_time`, ...) with both values, and starts with the numeric
    stack's differences when the golden log was recorded on another one.
    """
    for n, (g_text, a_text) in enumerate(zip(golden, actual), start=1):
        g, a = json.loads(g_text), json.loads(a_text)
        field = _first_field(g, a)
        if field is not None:
            name, g_value, a_value = field
            return (
                f"{_stack_note(golden, actual)}{source}:{n}: {g.get('type')} on {g.get('stream')} differs in "
                f"{name}: golden {_short(g_value)}, now {_short(a_value)}\n{_hint()}"
            )
    if len(golden) != len(actual):
        n = min(len(golden), len(actual)) + 1
        longer = golden if len(golden) > len(actual) else actual
        which = "only the golden log" if longer is golden else "only the re-run"
        return (
            f"{_stack_note(golden, actual)}{source}:{n}: the golden log has {len(golden)} lines, the re-run "
            f"{len(actual)}; {which} has line {n}: {_short(longer[n - 1])}\n{_hint()}"
        )
    return None


def _numerics(lines: Sequence[str]) -> dict:
    for text in lines:
        obj = json.loads(text)
        if obj.get("type") == "SimulationStarted":
            return obj["payload"].get("numerics") or {}
    return {}


def _stack_note(golden: Sequence[str], actual: Sequence[str]) -> str:
    note = stack_difference(_numerics(golden), _numerics(actual) or None)
    return f"{note}: suspect it first.\n" if note else ""


def _first_field(g: dict, a: dict) -> tuple[str, object, object] | None:
    for key in KEYS:
        gv, av = g.get(key, "<absent>"), a.get(key, "<absent>")
        if key in ("payload", "metadata") and isinstance(gv, dict) and isinstance(av, dict):
            skip = WALL_CLOCK_FIELDS | MACHINE_FIELDS if key == "payload" else frozenset()
            for sub in [k for k in gv if k not in skip] + [k for k in av if k not in gv and k not in skip]:
                if gv.get(sub, "<absent>") != av.get(sub, "<absent>"):
                    return f"{key}.{sub}", gv.get(sub, "<absent>"), av.get(sub, "<absent>")
        elif gv != av:
            return key, gv, av
    return None


def _short(value: object, limit: int = 300) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _hint() -> str:
    return (
        f"If the change is intended, run `{REGENERATE}` and commit the diff of tests/golden/ "
        "with it; the diff is the behaviour change a reviewer reads."
    )
