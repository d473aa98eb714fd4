"""Bad files never reach the log: a world or scenario file is checked before anything is appended."""

from __future__ import annotations

from pathlib import Path

import pytest

from orchestrator.errors import ConfigurationError
from orchestrator.knowledge.bootstrap import ensure_world_loaded
from orchestrator.knowledge.world import lab_world_path
from orchestrator.resources import data_path
from orchestrator.runtime.cases import case_4_1, run_case
from orchestrator.store import open_store
from sim.scenario import ScenarioError

LAB = lab_world_path().read_text(encoding="utf-8")


def _world(tmp_path: Path, old: str, new: str) -> Path:
    assert old in LAB
    path = tmp_path / "world.ttl"
    path.write_text(LAB.replace(old, new, 1), encoding="utf-8")
    return path


@pytest.mark.parametrize(
    ("old", "new", "where", "message"),
    [
        ("on:box_1 a on:box ;", "on:box_1 a on:box ;;; <<", ":83:", "invalid Turtle"),
        (
            'amr:xCoordinate "8.0"^^xsd:decimal',
            'amr:xCoordinate "eight"',
            ":35:",
            "xCoordinate 'eight' is not a number",
        ),
    ],
    ids=["syntax", "number"],
)
def test_a_broken_world_file_is_named_by_file_and_line_and_nothing_is_written(tmp_path, old, new, where, message):
    broken = _world(tmp_path, old, new)
    with open_store(f"sqlite:///{tmp_path / 'log.db'}") as store:
        for _ in range(2):  # a retry writes nothing either
            with pytest.raises(ConfigurationError) as info:
                ensure_world_loaded(store, broken)
            assert str(info.value).startswith(f"{broken}{where}") and message in str(info.value)
            assert store.last_position() == 0
        assert ensure_world_loaded(store, lab_world_path()) == 1
        assert ensure_world_loaded(store, broken) is None  # a world in the log is never replaced
        assert store.last_position() == 1


def test_a_world_without_locations_or_robots_is_refused(tmp_path):
    empty = tmp_path / "empty.ttl"
    empty.write_text("@prefix on: <http://www.semanticweb.org/idmind#> .\non:x a on:thing .\n", encoding="utf-8")
    with open_store(f"sqlite:///{tmp_path / 'log.db'}") as store:
        with pytest.raises(ConfigurationError, match=f"{empty}: the world has no locations"):
            ensure_world_loaded(store, empty)
        assert store.last_position() == 0


def test_a_mission_on_a_broken_scenario_writes_nothing(tmp_path):
    scenario = tmp_path / "broken.yaml"
    base = data_path("domains", "lab", "scenario.yaml")
    scenario.write_text(f"name: broken\nbase: {base}\nrobots: [{{name: idmind, start: nowhere_at_all}}]\n")
    case = case_4_1()
    case = type(case)(**{**case.__dict__, "scenario": str(scenario)})
    with open_store(f"sqlite:///{tmp_path / 'log.db'}") as store:
        with pytest.raises(ScenarioError) as info:
            run_case(case, store)
        assert str(info.value).startswith(f"{scenario}:3:") and "nowhere_at_all" in str(info.value)
        assert store.last_position() == 0
