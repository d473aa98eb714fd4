"""`replay --all --verify --jobs N`: the missions of a log verified in N processes.

Missions replay independently (each against its robot's world as the log has it), so the log's
missions are dealt round-robin to N processes and the reports come back in the log's order of
goals; as a single-process verify does, the answer stops at the first mission that diverges.
The log is read once: where the platform forks and the calling process runs no other thread (the
CLI), the processes are forked and share the records already read; otherwise each starts a clean
interpreter (no inherited connections or threads) that reads the log itself.
"""

from __future__ import annotations

import contextlib
import gc
import multiprocessing
import threading
from collections.abc import Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor

from orchestrator.knowledge.rules import RecoveryRules
from orchestrator.replay.verify import ReplayReport, mission_ids, verify
from orchestrator.store import RecordedEvent, open_store

#: What a forked process verifies against: the parent's records and rules (set only while its pool runs).
_INHERITED: dict[str, tuple[Sequence[RecordedEvent], RecoveryRules]] = {}


def verify_in_processes(
    url: str, jobs: int, *, records: Sequence[RecordedEvent] | None = None, fork: bool | None = None
) -> list[ReplayReport]:
    """Every mission of the log at `url` verified in `jobs` processes; reports in goal order, up to the
    first divergence. `records`: the log, when the caller has read it already. `fork`: share the records
    with forked processes (default: where that is safe, see the module docstring)."""
    if jobs < 1:
        raise ValueError(f"jobs must be at least 1, not {jobs}")
    if records is None:
        with open_store(url) as store:
            records = store.read_all()
    ids = mission_ids(records)
    if jobs == 1 or len(ids) < 2:
        with open_store(url) as store:
            return verify(store, records=records)
    shares = [ids[k::jobs] for k in range(jobs) if ids[k::jobs]]
    if fork is None:
        fork = "fork" in multiprocessing.get_all_start_methods() and threading.active_count() == 1
    context = multiprocessing.get_context("fork" if fork else "spawn")
    # A fork pool starts all its processes before its own threads, so none is forked mid-lock.
    with _inherited_by_forks(records if fork else None), ProcessPoolExecutor(len(shares), context) as pool:
        results = list(pool.map(_verify_share, [url] * len(shares), shares))
    by_mission = {report.mission_id: report for share in results for report in share}
    reports: list[ReplayReport] = []
    for mid in ids:
        report = by_mission.get(mid)
        if report is None:  # its share stopped at an earlier divergence of its own
            break
        reports.append(report)
        if not report.identical:
            break
    return reports


@contextlib.contextmanager
def _inherited_by_forks(records: Sequence[RecordedEvent] | None) -> Iterator[None]:
    """While it lasts, processes forked from this one verify against `records` (None: nothing inherited)."""
    if records is None:
        yield
        return
    _INHERITED["log"] = (records, RecoveryRules.load())
    # The records go to the permanent generation: a child's collections then never write to their
    # headers, so the pages holding them stay shared instead of being copied (the gc docs' advice).
    gc.freeze()
    try:
        yield
    finally:
        gc.unfreeze()
        _INHERITED.clear()


def _verify_share(url: str, missions: list[str]) -> list[ReplayReport]:
    # Forked: the parent's records and rules; spawned: nothing inherited, the log is read here.
    records, rules = _INHERITED.get("log", (None, None))
    with open_store(url) as store:
        return verify(store, missions=missions, records=records, rules=rules)


__all__ = ["verify_in_processes"]
