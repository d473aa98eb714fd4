"""Locate the data shipped with amrorch: `ontology/`, `domains/`, `migrations/`, `docs/queries/` (as `queries`).

In a source checkout (or an editable install) they are the top-level folders of
the repository; in an installed wheel they live under `orchestrator/data/`.
"""

from __future__ import annotations

import functools
import importlib.resources
from pathlib import Path

_SOURCE_ROOT = Path(__file__).resolve().parent.parent
#: Each shipped data folder by its kind, where it sits in a source checkout.
_SOURCE_FOLDERS = {"ontology": "ontology", "domains": "domains", "migrations": "migrations", "queries": "docs/queries"}


def data_path(kind: str, *parts: str) -> Path:
    """Path of a shipped data file or folder, e.g. `data_path("domains", "lab", "world.ttl")`."""
    if kind not in _SOURCE_FOLDERS:
        raise ValueError(f"unknown data folder {kind!r}")
    return _data_folder(kind).joinpath(*parts)


@functools.cache
def _data_folder(kind: str) -> Path:
    # Where the package's data lives does not change while it runs: looked up once per kind
    # (planning and diagnosis ask for their files at every plan and failure).
    source = _SOURCE_ROOT / _SOURCE_FOLDERS[kind]
    if (_SOURCE_ROOT / "pyproject.toml").is_file() and source.is_dir():
        return source
    return Path(str(importlib.resources.files("orchestrator"))) / "data" / kind
