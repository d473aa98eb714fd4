import re
import xml.etree.ElementTree as ET

import pytest

from orchestrator.bt import RUNNING, SUCCESS, Registry, TreeXmlError, load_tree
from orchestrator.errors import PlanningError
from orchestrator.planning.bt_export import plan_to_bt_xml, split_by_robot
from orchestrator.planning.bt_nodes import register_plan_actions, register_plan_feasible
from orchestrator.planning.manager import make_plan
from orchestrator.planning.outcomes import PlanFound
from orchestrator.planning.synthetic import synthetic_world

# Fig. 6(b) of the paper, verbatim.
FIG_6_XML = """
<root BTCPP_format="4">
  <BehaviorTree ID="PlanManagerTree">
    <ReactiveSequence>
      <PlanFeasible/>
      <Sequence>
        <undock r="idmind"/>
        <move_base source="dock" destination="warehouse_1" r="idmind"/>
        <wait_until_loading l="warehouse_1" o="box_1" r="idmind"/>
        <move_base source="warehouse_1" destination="workstation_1" r="idmind"/>
        <wait_until_unload l="workstation_1" o="box_1" r="idmind"/>
        <dock r="idmind"/>
      </Sequence>
    </ReactiveSequence>
  </BehaviorTree>
</root>
"""


def _canonical(xml: str) -> str:
    return re.sub(r"\s+", "", xml)


def test_golden_fig_6_from_the_domain_and_the_4_1_problem(world_4_1):
    _, outcome = make_plan(world_4_1)
    assert isinstance(outcome, PlanFound)
    assert _canonical(plan_to_bt_xml(outcome.actions, world_4_1)) == _canonical(FIG_6_XML)


def test_fig_15_tree_after_replanning(world_4_1_replanned):
    _, outcome = make_plan(world_4_1_replanned)
    tree = ET.fromstring(plan_to_bt_xml(outcome.actions, world_4_1_replanned))
    steps = [(el.tag, dict(el.attrib)) for el in tree.find("BehaviorTree/ReactiveSequence/Sequence")]
    assert steps == [
        ("undock", {"r": "idmind"}),
        ("move_base", {"source": "dock", "destination": "workstation_2", "r": "idmind"}),
        ("wait_until_loading", {"l": "workstation_2", "o": "box_1", "r": "idmind"}),
        ("move_base", {"source": "workstation_2", "destination": "workstation_1", "r": "idmind"}),
        ("wait_until_unload", {"l": "workstation_1", "o": "box_1", "r": "idmind"}),
        ("dock", {"r": "idmind"}),
    ]


def test_fig_16_plan_serves_the_cylinder_first_then_the_box(world_4_2):
    _, outcome = make_plan(world_4_2)
    assert outcome.actions == (
        ("undock", "idmind"),
        ("move_base", "dock", "warehouse_2", "idmind"),
        ("wait_until_loading", "warehouse_2", "cylinder_1", "idmind"),
        ("move_base", "warehouse_2", "workstation_2", "idmind"),
        ("wait_until_unload", "workstation_2", "cylinder_1", "idmind"),
        ("wait_until_loading", "workstation_2", "box_1", "idmind"),
        ("move_base", "workstation_2", "workstation_1", "idmind"),
        ("wait_until_unload", "workstation_1", "box_1", "idmind"),
        ("dock", "idmind"),
    )


def test_objects_missing_from_the_world_are_named(world_4_1):
    plan = (("undock", "idmind"), ("move_base", "dock", "warehouse_9", "robot_x"))
    with pytest.raises(PlanningError, match="does not know: robot_x, warehouse_9"):
        plan_to_bt_xml(plan, world_4_1)


def test_an_action_without_a_bt_node_is_rejected(world_4_1):
    with pytest.raises(PlanningError, match="actions with no BT node: charge"):
        plan_to_bt_xml((("charge", "idmind"),), world_4_1)


def test_wrong_argument_count_is_rejected(world_4_1):
    with pytest.raises(PlanningError, match="move_base takes 3 arguments"):
        plan_to_bt_xml((("move_base", "dock", "idmind"),), world_4_1)


def test_several_robots_get_one_parallel_branch_each():
    world = synthetic_world(3, 6, 10)
    _, outcome = make_plan(world)
    root = ET.fromstring(plan_to_bt_xml(outcome.actions, world))
    sequence = root.find("BehaviorTree/ReactiveSequence/Sequence")
    (parallel,) = list(sequence)
    assert parallel.tag == "Parallel" and parallel.attrib == {"success_count": "3", "failure_count": "1"}
    branches = list(parallel)
    assert [b.tag for b in branches] == ["Sequence"] * 3
    robots = [{step.attrib["r"] for step in branch} for branch in branches]
    assert robots == [{"robot_0"}, {"robot_1"}, {"robot_2"}]
    assert sum(len(b) for b in branches) == len(outcome.actions)


def test_branches_hold_each_robots_steps_in_plan_order():
    steps = [
        ("undock", {"r": "r2"}),
        ("wait_until_unload", {"l": "a", "o": "box_1", "r": "r1"}),
        ("wait_until_loading", {"l": "a", "o": "box_1", "r": "r2"}),
    ]
    # a hand-over is no longer refused: tests/planning/test_plan_orderings.py keeps it in order
    assert split_by_robot(steps) == [("r2", [0, 2]), ("r1", [1])]


def _registry(log):
    registry = Registry()
    register_plan_actions(registry, lambda node: log.append((node.id, node.get_input("r"))) or SUCCESS)
    register_plan_feasible(registry, lambda node: True)
    return registry


def test_generated_tree_loads_and_runs_in_the_bt_engine(world_4_1):
    _, outcome = make_plan(world_4_1)
    log = []
    tree = load_tree(plan_to_bt_xml(outcome.actions, world_4_1), _registry(log))
    assert tree.tick() and tree.status == SUCCESS
    assert [entry[0] for entry in log] == [a[0] for a in outcome.actions]


def test_multi_robot_tree_loads_in_the_bt_engine():
    world = synthetic_world(2, 4, 8)
    _, outcome = make_plan(world)
    log = []
    tree = load_tree(plan_to_bt_xml(outcome.actions, world), _registry(log))
    status = tree.tick() and tree.status
    assert status in (SUCCESS, RUNNING)
    while tree.status == RUNNING:
        tree.tick()
    assert tree.status == SUCCESS and len(log) == len(outcome.actions)


def test_engine_rejects_the_tree_without_the_plan_nodes(world_4_1):
    _, outcome = make_plan(world_4_1)
    registry = Registry()
    register_plan_feasible(registry, lambda node: True)
    with pytest.raises(TreeXmlError, match="<string>:6: unknown node <undock>"):
        load_tree(plan_to_bt_xml(outcome.actions, world_4_1), registry)
