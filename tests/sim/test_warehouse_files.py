"""The shipped `warehouse` scenario is what `ops/tools/make_warehouse.py` writes, byte for byte."""

from __future__ import annotations

import importlib.util
from pathlib import Path

from sim.scenario import load_scenario, resolve_scenario, shipped_scenarios

ROOT = Path(__file__).resolve().parents[2]


def _tool():
    spec = importlib.util.spec_from_file_location("make_warehouse", ROOT / "ops" / "tools" / "make_warehouse.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_committed_warehouse_files_are_what_the_tool_writes(tmp_path):
    tool = _tool()
    tool.write(tmp_path, tool.ROBOTS, tool.BOXES)
    committed = ROOT / "domains" / "warehouse"
    for name in ("scenario.yaml", "map.yaml", "map.pgm"):
        assert (tmp_path / name).read_bytes() == (committed / name).read_bytes(), f"{name}: rerun the tool"


def test_the_warehouse_loads_as_a_shipped_scenario_with_a_dock_per_robot():
    assert "warehouse" in shipped_scenarios()
    scenario = load_scenario("warehouse")
    assert resolve_scenario("warehouse").parent.name == "warehouse"
    assert len(scenario.robots) == 20
    starts = [r.start for r in scenario.robots]
    assert len(set(starts)) == len(starts), "two robots share a dock"
    assert all(scenario.locations[s].kind == "dock" for s in starts)
    ids = [item.id for item in scenario.items]
    assert len(ids) == len(set(ids))
    assert {scenario.locations[item.location].kind for item in scenario.items} == {"warehouse"}
