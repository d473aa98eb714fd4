"""A plan becomes BehaviorTree.CPP v4 XML of the shape of Fig. 6.

`<ReactiveSequence>` of the `PlanFeasible` condition and a `<Sequence>` of the plan's
actions, ports from `actions.ACTION_PORTS`. A plan of several robots gets one
`<Parallel>` inside the Sequence, one Sequence branch per robot in order of first
appearance; where a step must come after another robot's (`orderings.py`: a
priority's must-precede, a hand-over), the other step is followed by `SetStepDone`
and this one preceded by `WaitForStep` on the same `{step_N_done}` entry, all reset
by `SetStepPending` before the Parallel starts. It writes XML only; loading it is
the BT engine's job.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence

from orchestrator.errors import PlanningError
from orchestrator.planning.actions import (
    ACTION_PORTS,
    PLAN_FEASIBLE,
    ROBOT_PORT,
    SET_STEP_DONE,
    SET_STEP_PENDING,
    STEP_DONE_PORT,
    WAIT_FOR_STEP,
    action_ports,
)
from orchestrator.planning.orderings import cross_robot_waits, step_dependencies
from orchestrator.planning.pddl_check import parse_task
from orchestrator.planning.problem import ROADS, build_task
from orchestrator.planning.validate import step_accesses
from orchestrator.planning.world import WorldState

TREE_ID = "PlanManagerTree"
Step = tuple[str, dict[str, str]]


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
        waits = plan_waits(actions, world)
        signalled = sorted({step for awaited in waits.values() for step in awaited})
        for step in signalled:
            ET.SubElement(sequence, SET_STEP_PENDING, {STEP_DONE_PORT: step_done_entry(step)})
        parallel = ET.SubElement(sequence, "Parallel", {"success_count": str(len(branches)), "failure_count": "1"})
        for _, branch in branches:
            robot_sequence = ET.SubElement(parallel, "Sequence")
            for index in branch:
                for step in waits.get(index, ()):
                    ET.SubElement(robot_sequence, WAIT_FOR_STEP, {STEP_DONE_PORT: step_done_entry(step)})
                name, ports = steps[index]
                ET.SubElement(robot_sequence, name, ports)
                if index in signalled:
                    ET.SubElement(robot_sequence, SET_STEP_DONE, {STEP_DONE_PORT: step_done_entry(index)})
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode") + "\n"


def step_done_entry(step: int) -> str:
    """The blackboard reference a plan step's completion is signalled on (0-based step index)."""
    return f"{{step_{step}_done}}"


def plan_waits(actions: Sequence[tuple[str, ...]], world: WorldState) -> dict[int, tuple[int, ...]]:
    """Step -> the other robots' steps it must wait for, from the plan run on `world`'s problem.

    The problem is the ROADS one: every location is an object whatever moves the plan
    was made with, and roads are static, so they never order two steps.
    """
    task = build_task(world, moves=ROADS)
    parsed = parse_task(task.domain_text, task.domain_file, task.problem_text, task.problem_file)
    dependencies = step_dependencies(step_accesses(parsed.domain, parsed.problem, actions))
    return cross_robot_waits([action_ports(a)[ROBOT_PORT] for a in actions], dependencies)


def check_plan_objects(actions: Sequence[tuple[str, ...]], world: WorldState) -> None:
    """Every object a plan names must exist in the world state (paper, Sec. 3.1.1)."""
    known = world.object_names()
    unknown = sorted({arg for action in actions for arg in action[1:] if arg not in known})
    if unknown:
        raise PlanningError(f"the plan names objects the world state does not know: {', '.join(unknown)}")
    unknown_actions = sorted({a[0] for a in actions if a[0] not in ACTION_PORTS})
    if unknown_actions:
        raise PlanningError(f"the plan has actions with no BT node: {', '.join(unknown_actions)}")


def split_by_robot(steps: Sequence[Step]) -> list[tuple[str, list[int]]]:
    """The indices of each robot's steps, in plan order; robots in order of first appearance."""
    branches: dict[str, list[int]] = {}
    for index, (_, ports) in enumerate(steps):
        branches.setdefault(ports[ROBOT_PORT], []).append(index)
    return list(branches.items())
