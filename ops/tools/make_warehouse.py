"""Write the generated warehouse as the shipped scenario `warehouse`: `domains/warehouse/`.

`sim.warehouse.generate_warehouse` builds the map and the scenario in code; this
writes them as files (map.pgm + map.yaml in map_server format, scenario.yaml) so
that `fleet.source = "sim:warehouse"` and `amrorch sim run warehouse` load it like
any other scenario, and an integrator can copy and edit it. The orchestrator's world
model of it is made from the scenario (`orchestrator.knowledge.scenario_world`).
Reproducible: `.venv/bin/python ops/tools/make_warehouse.py [--robots 20] [--boxes 20]`;
`tests/sim/test_warehouse_files.py` checks the committed files are what this writes.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from sim.specs import Scenario
from sim.warehouse import generate_warehouse

ROBOTS, BOXES = 20, 20
OUT = Path(__file__).resolve().parents[2] / "domains" / "warehouse"


def scenario_yaml(scenario: Scenario, boxes: int) -> str:
    """The scenario file of a generated warehouse (its map file is `map.yaml` beside it)."""
    lines = [
        "# The generated warehouse (sim/warehouse.py), written by ops/tools/make_warehouse.py: do not edit by",
        "# hand, run the tool. Rack banks with aisles, pick faces (warehouse), drop stations (workstation),",
        "# a dock a robot in the west bay, an operator at every pick and drop location.",
        "name: warehouse",
        "map: map.yaml",
        "duration: 28800",
        f"pose_period: {scenario.pose_period}",
        "",
        "locations:",
    ]
    for name, loc in scenario.locations.items():
        lines.append(f"  {name}: {{kind: {loc.kind}, pose: [{loc.pose.x}, {loc.pose.y}, {loc.pose.theta}]}}")
    lines += ["", "robots:"]
    lines += [f"  - {{name: {r.name}, start: {r.start}}}" for r in scenario.robots]
    lines += ["", "operators:"]
    for op in scenario.operators:
        lines.append(
            f"  - {{name: {op.name}, location: {op.location}, load_time: [{op.load_time[0]}, {op.load_time[1]}], "
            f"unload_time: [{op.unload_time[0]}, {op.unload_time[1]}]}}"
        )
    lines += ["", "inventory:"]
    for pick in sorted({item.location for item in scenario.items}, key=list(scenario.locations).index):
        lines.append(f"  {pick}:")
        lines.append(f'    - {{type: box, count: {boxes}, names: "box_{pick}_{{n:02d}}"}}')
    return "\n".join(lines) + "\n"


def write(out: Path, robots: int, boxes: int) -> None:
    grid, scenario = generate_warehouse(robots, boxes_per_pick=boxes)
    out.mkdir(parents=True, exist_ok=True)
    grid.save(out / "map.yaml")
    (out / "scenario.yaml").write_text(scenario_yaml(scenario, boxes), encoding="utf-8")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", type=int, default=ROBOTS)
    parser.add_argument("--boxes", type=int, default=BOXES, help="boxes at every pick face")
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args()
    write(args.out, args.robots, args.boxes)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
