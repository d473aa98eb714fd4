"""Locate the data shipped with amrorch: `ontology/`, `domains/`, `migrations/`, `docs/queries/` (as `queries`).

In a source checkout (or an editable install) they are the top-level folders of
the repository; in an installed wheel they live under `orchestrator/data/`.
"""

from __future__ import annotations

import importlib.resources
from pathlib import Path

_SOURCE_ROOT = Path(__file__).resolve().parent.parent
#: Each shipped data folder by its kind, where it sits in a source checkout.
_SOURCE_FOLDERS = {"ontology": "ontology", "domains": "domains", "migrations": "migrations", "queries": "docs/queries"}


def data_path(kind: str, *parts: str) -> Path:
    """Path of a shipped data file or folder, e.g. `data_path("domains", "lab", "world.ttl")`."""
    if kind not in _SOURCE_FOLDERS:
        raise ValueError(f"unknown data folder {kind!r}")
    source = _SOURCE_ROOT / _SOURCE_FOLDERS[kind]
    if (_SOURCE_ROOT / "pyproject.toml").is_file() and source.is_dir():
        return source.joinpath(*parts)
    installed = Path(str(importlib.resources.files("orchestrator"))) / "data" / kind
    return installed.joinpath(*parts)
