"""A plan becomes BehaviorTree.CPP v4 XML of the shape of Fig. 6.

`<ReactiveSequence>` of the `PlanFeasible` condition and a `<Sequence>` of the plan's
actions, ports from `actions.ACTION_PORTS`. A plan of several robots gets one
`<Parallel>` inside the Sequence, one Sequence branch per robot in order of first
appearance. It writes XML only; loading it is the BT engine's job.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence

from orchestrator.errors import PlanningError
from orchestrator.planning.actions import ACTION_PORTS, PLAN_FEASIBLE, ROBOT_PORT, action_ports
from orchestrator.planning.world import WorldState

TREE_ID = "PlanManagerTree"


def plan_to_bt_xml(actions: Sequence[tuple[str, ...]], world: WorldState, *, tree_id: str = TREE_ID) -> str:
    """The BT XML of a plan; PlanningError naming the objects the world does not know."""
    check_plan_objects(actions, world)
    steps = [(action[0], action_ports(action)) for action in actions]
    root = ET.Element("root", {"BTCPP_format": "4"})
    tree = ET.SubElement(root, "BehaviorTree", {"ID": tree_id})
    reactive = ET.SubElement(tree, "ReactiveSequence")
    ET.SubElement(reactive, PLAN_FEASIBLE)
    sequence = ET.SubElement(reactive, "Sequence")
    branches = split_by_robot(steps)
    if len(branches) <= 1:
        for name, ports in steps:
            ET.SubElement(sequence, name, ports)
    else:
        parallel = ET.SubElement(sequence, "Parallel", {"success_count": str(len(branches)), "failure_count": "1"})
        for _, branch in branches:
            robot_sequence = ET.SubElement(parallel, "Sequence")
            for name, ports in branch:
                ET.SubElement(robot_sequence, name, ports)
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode") + "\n"


def check_plan_objects(actions: Sequence[tuple[str, ...]], world: WorldState) -> None:
    """Every object a plan names must exist in the world state (paper, Sec. 3.1.1)."""
    known = world.object_names()
    unknown = sorted({arg for action in actions for arg in action[1:] if arg not in known})
    if unknown:
        raise PlanningError(f"the plan names objects the world state does not know: {', '.join(unknown)}")
    unknown_actions = sorted({a[0] for a in actions if a[0] not in ACTION_PORTS})
    if unknown_actions:
        raise PlanningError(f"the plan has actions with no BT node: {', '.join(unknown_actions)}")


def split_by_robot(
    steps: Sequence[tuple[str, dict[str, str]]],
) -> list[tuple[str, list[tuple[str, dict[str, str]]]]]:
    """Steps per robot, robots in order of first appearance.

    Branches run in parallel, so a component handled by two robots (a hand-over)
    would race: that is an error naming the component, not a silent reordering.
    """
    branches: dict[str, list[tuple[str, dict[str, str]]]] = {}
    handler: dict[str, str] = {}
    for name, ports in steps:
        robot = ports[ROBOT_PORT]
        branches.setdefault(robot, []).append((name, ports))
        component = ports.get("o")
        if component is not None and handler.setdefault(component, robot) != robot:
            raise PlanningError(
                f"the plan hands {component!r} from robot {handler[component]!r} to {robot!r}; "
                "per-robot Parallel branches cannot order that"
            )
    return list(branches.items())
