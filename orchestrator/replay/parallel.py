"""`replay --all --verify --jobs N`: the missions of a log verified in N processes.

Missions replay independently (each against its robot's world as the log has it), so the log's
missions are dealt round-robin to N processes, each reads the log itself and verifies its share,
and the reports come back in the log's order of goals; as a single-process verify does, the
answer stops at the first mission that diverges.
"""

from __future__ import annotations

import multiprocessing
from concurrent.futures import ProcessPoolExecutor

from orchestrator.replay.verify import ReplayReport, mission_ids, verify
from orchestrator.store import open_store


def verify_in_processes(url: str, jobs: int) -> list[ReplayReport]:
    """Every mission of the log at `url` verified in `jobs` processes; reports in goal order, up to the
    first divergence."""
    if jobs < 1:
        raise ValueError(f"jobs must be at least 1, not {jobs}")
    with open_store(url) as store:
        ids = mission_ids(store.read_all())
    if jobs == 1 or len(ids) < 2:
        with open_store(url) as store:
            return verify(store)
    shares = [ids[k::jobs] for k in range(jobs) if ids[k::jobs]]
    context = multiprocessing.get_context("spawn")  # a clean interpreter: no inherited connections or threads
    with ProcessPoolExecutor(max_workers=len(shares), mp_context=context) as pool:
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


def _verify_share(url: str, missions: list[str]) -> list[ReplayReport]:
    with open_store(url) as store:
        return verify(store, missions=missions)


__all__ = ["verify_in_processes"]
