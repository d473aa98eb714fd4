"""Running missions in the simulated lab for the tests, and reading their decisions back."""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

from orchestrator.resources import data_path
from orchestrator.runtime.cases import CaseStudy, run_case
from orchestrator.store import EventStore, open_store


def store_at(tmp_path: Path, name: str = "log") -> EventStore:
    return open_store(f"sqlite:///{tmp_path / (name + '.db')}")


def scenario_file(tmp_path: Path, name: str, body: str, base: str = "case_4_1.yaml") -> str:
    """A scenario inheriting a shipped lab scenario, with `body` (YAML) on top."""
    path = tmp_path / f"{name}.yaml"
    path.write_text(f"name: {name}\nbase: {data_path('domains', 'lab', base)}\n{body}")
    return str(path)


def events(store: EventStore, mission_id: str, *types: str) -> list:
    return [r.event for r in store.read_stream(f"mission-{mission_id}") if not types or r.event_type in types]


def plans(store: EventStore, mission_id: str) -> list[tuple[tuple[str, ...], ...]]:
    return [e.actions for e in events(store, mission_id, "PlanProduced")]


def log_digest(store: EventStore) -> str:
    """Hash of the whole log without wall-clock fields (recorded_at, planner wall_time)."""
    h = hashlib.sha256()
    for r in store.read_all(decode=False):
        payload = {k: v for k, v in r.payload.items() if k != "wall_time"}
        h.update(
            json.dumps(
                [
                    r.position,
                    r.stream_id,
                    r.stream_version,
                    r.event_type,
                    r.schema_version,
                    payload,
                    r.metadata,
                    r.sim_time,
                ],
                sort_keys=True,
            ).encode()
        )
    return h.hexdigest()


def ontology_copy(tmp_path: Path) -> Path:
    """A copy of the shipped ontology to edit (rules are data)."""
    target = tmp_path / "ontology"
    shutil.copytree(data_path("ontology"), target)
    return target


def run(case: CaseStudy, store: EventStore, **kwargs):
    return run_case(case, store, **kwargs)
