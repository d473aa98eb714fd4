"""The wheel ships every package and the data folders (pyproject lists packages explicitly)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_every_code_package_is_listed_in_pyproject():
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {
        ".".join(init.parent.relative_to(ROOT).parts)
        for top in ("orchestrator", "sim")
        for init in (ROOT / top).rglob("__init__.py")
    }
    assert found - listed == set(), f"add to [tool.setuptools] packages: {sorted(found - listed)}"


def test_data_folders_are_mapped_into_the_wheel():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    for folder in ("ontology", "domains", "migrations"):
        assert config["package-dir"][f"orchestrator.data.{folder}"] == folder
        assert (ROOT / folder).is_dir()
    assert config["package-dir"]["orchestrator.data.queries"] == "docs/queries"


def _requirement_name(spec: str) -> str:
    return re.split(r"[\s<>=!~;\[]", spec, maxsplit=1)[0].lower().replace("_", "-")


def test_every_dependency_is_pinned_with_hashes_in_the_lock_file():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    wanted = {_requirement_name(s) for s in project["dependencies"]}
    for extra in project["optional-dependencies"].values():
        wanted |= {_requirement_name(s) for s in extra}
    lock = (ROOT / "requirements.lock").read_text()
    pinned = {m.group(1).lower() for m in re.finditer(r"^([A-Za-z0-9._-]+)==\S+", lock, re.M)}
    assert wanted - pinned == set(), f"run `make lock`: not in requirements.lock: {sorted(wanted - pinned)}"
    blocks = re.split(r"\n(?=[A-Za-z0-9])", lock.split("\n", 1)[1] if lock.startswith("#") else lock)
    unhashed = [b.split()[0] for b in blocks if "==" in b.split("\n", 1)[0] and "--hash=sha256:" not in b]
    assert unhashed == [], f"requirements.lock entries without hashes: {unhashed}"


def test_building_the_wheel_prints_no_warnings(tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-w", str(tmp_path), str(ROOT)],
        capture_output=True,
        text=True,
        env={**os.environ, "PIP_DISABLE_PIP_VERSION_CHECK": "1"},
    )
    assert result.returncode == 0, result.stderr
    output = result.stdout + result.stderr
    noisy = [line for line in output.splitlines() if re.search(r"warning|would be ignored|deprecat", line, re.I)]
    assert noisy == [], "\n".join(noisy[:20])
    (wheel,) = tmp_path.glob("amrorch-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for member in (
        "orchestrator/data/domains/lab/world.ttl",
        "orchestrator/data/migrations/versions/0001_events.py",
        "orchestrator/data/ontology/rules.ttl",
        "orchestrator/fmath.py",
        "orchestrator/data/queries/listing-1.rq",
        "orchestrator/service/console/index.html",
        "orchestrator/service/console/js/app.js",
        "orchestrator/service/console/vendor/d3-hierarchy/LICENSE",
    ):
        assert member in names, f"{member} is missing from the wheel"
