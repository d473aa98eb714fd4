"""Fixtures for the knowledge tests: a fresh SQLite log with the lab world, and case study 4.1."""

from __future__ import annotations

from pathlib import Path

import pytest

from orchestrator.knowledge.bootstrap import ensure_world_loaded
from orchestrator.store import EventStore, open_store


@pytest.fixture
def db_url(tmp_path: Path) -> str:
    return f"sqlite:///{tmp_path / 'log.db'}"


@pytest.fixture
def store(db_url: str) -> EventStore:
    s = open_store(db_url)
    ensure_world_loaded(s)
    yield s
    s.close()
