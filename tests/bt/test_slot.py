import pytest

from orchestrator.bt import (
    FAILURE,
    RUNNING,
    SUCCESS,
    InputPort,
    Registry,
    Tree,
    TreeExecutionError,
    TreeSlot,
    load_root,
    load_tree,
    save_tree,
)

PLAN = """<root BTCPP_format="4"><BehaviorTree ID="PlanManagerTree">
  <ReactiveSequence><PlanFeasible/><Sequence>
    <move_base source="dock" destination="{dest}" r="idmind"/><dock r="idmind"/>
  </Sequence></ReactiveSequence></BehaviorTree></root>"""

MAIN = """<root BTCPP_format="4"><BehaviorTree ID="MainTree">
  <Sequence><Dispatch/><ExecutePlan/></Sequence></BehaviorTree></root>"""


@pytest.fixture
def registry():
    reg = Registry()
    reg.halted = []  # type: ignore[attr-defined]
    reg.register_condition("PlanFeasible", lambda n: True)
    reg.register_action(
        "move_base",
        lambda n: RUNNING,
        lambda n: (n.context["arrived"] and SUCCESS) or RUNNING,
        lambda n: reg.halted.append(n.path),
        ports=[InputPort("source"), InputPort("destination"), InputPort("r")],
    )
    reg.register_action("dock", lambda n: SUCCESS, ports=[InputPort("r")])
    reg.register(TreeSlot, "ExecutePlan")

    def dispatch(node):
        slot = node.tree.node("MainTree/Sequence/ExecutePlan")
        slot.install(load_root(node.context["plan"], reg)[1])
        slot.installed.blackboard.set("dest", "warehouse_1")
        return SUCCESS

    reg.register_action("Dispatch", dispatch)
    return reg


def test_plan_installed_during_a_tick_runs_under_the_slot_path(registry):
    ctx = {"plan": PLAN, "arrived": False}
    tree = load_tree(MAIN, registry, context=ctx)
    first = tree.tick()
    assert ("MainTree/Sequence/ExecutePlan/ReactiveSequence/Sequence/move_base", "IDLE", "RUNNING") in first
    assert tree.status is RUNNING
    assert tree.tick() == []
    ctx["arrived"] = True
    tree.tick()
    assert tree.status is SUCCESS


def test_swapping_the_plan_halts_the_running_action_once_and_reports_it(registry):
    tree = load_tree(MAIN, registry, context={"plan": PLAN, "arrived": False})
    tree.tick()
    slot = tree.node("MainTree/Sequence/ExecutePlan")
    slot.install(load_root(PLAN.replace("{dest}", "ws_2"), registry)[1])
    assert registry.halted == ["MainTree/Sequence/ExecutePlan/ReactiveSequence/Sequence/move_base"]
    transitions = tree.tick()  # the swap's transitions come with the next tick
    assert transitions[0] == ("MainTree/Sequence/ExecutePlan/ReactiveSequence/PlanFeasible", "SUCCESS", "IDLE")
    path = "MainTree/Sequence/ExecutePlan/ReactiveSequence/Sequence/move_base"
    assert transitions.index((path, "RUNNING", "IDLE")) < transitions.index((path, "IDLE", "RUNNING"))
    assert len(registry.halted) == 1
    assert (
        tree.node("MainTree/Sequence/ExecutePlan/ReactiveSequence/Sequence/move_base").get_input("destination")
        == "ws_2"
    )


def test_empty_slot_fails_and_save_omits_runtime_content(registry):
    tree = load_tree(MAIN.replace("<Dispatch/>", ""), registry)
    tree.tick()
    assert tree.status is FAILURE
    registry_tree = load_tree(MAIN, registry, context={"plan": PLAN, "arrived": False})
    registry_tree.tick()
    text = save_tree(registry_tree)
    assert "<ExecutePlan/>" in text and "move_base" not in text.split("<TreeNodesModel>")[0]
    assert load_tree(text, registry).structure() == registry_tree.structure()


def test_clear_halts_and_removes_the_plan(registry):
    tree = load_tree(MAIN, registry, context={"plan": PLAN, "arrived": False})
    tree.tick()
    slot = tree.node("MainTree/Sequence/ExecutePlan")
    slot.clear()
    assert slot.installed is None and len(registry.halted) == 1
    with pytest.raises(KeyError):
        tree.node("MainTree/Sequence/ExecutePlan/ReactiveSequence")


def test_slot_outside_a_tree_cannot_install(registry):
    with pytest.raises(TreeExecutionError, match="must be in a Tree"):
        TreeSlot("s").install(registry.build("dock", attrs={"r": "x"}))
    assert isinstance(Tree(TreeSlot("s")), Tree)
