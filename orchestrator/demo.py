"""`amrorch demo`: case study 4.1 end to end on a fresh SQLite database, printed as an audit.

The lab of Fig. 11 in the simulator; the order for box_1; the stock check that
finds it missing; diagnosis, the rule that fired, Listings 1-2, the candidates with
their distances, the chosen workstation, the new plan and the delivery.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import sqlalchemy as sa

from orchestrator.audit import format_timeline, mission_timeline
from orchestrator.runtime.cases import case_4_1, run_case
from orchestrator.runtime.lockstep import MissionEnd
from orchestrator.store import open_store


def run_demo(url: str, echo: Callable[[str], None] = print) -> MissionEnd:
    """Run case 4.1 on a fresh database at `url` and print its audit."""
    parsed = sa.make_url(url)
    if parsed.get_backend_name() == "sqlite" and parsed.database:
        for suffix in ("", "-wal", "-shm"):
            Path(parsed.database + suffix).unlink(missing_ok=True)
    case = case_4_1()
    with open_store(url) as store:
        began = time.perf_counter()
        result = run_case(case, store)
        wall = time.perf_counter() - began
        entries, ticks = mission_timeline(store, case.mission_id)
        stats = store.stats()
    echo(f"case study {case.name}: mission {case.mission_id} on {store.url_for_display}")
    echo(format_timeline(entries, ticks))
    echo("")
    echo(
        f"outcome: {result.outcome}; delivered {', '.join(result.delivered) or 'nothing'}; "
        f"{result.sim_time:.1f} s of sim time in {wall:.1f} s wall; "
        f"{stats.events} events in {stats.streams} streams"
    )
    return result
