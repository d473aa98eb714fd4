import pytest

from orchestrator.bt import (
    IDLE,
    RUNNING,
    SUCCESS,
    Fallback,
    Parallel,
    ReactiveSequence,
    RecoveryNode,
    Sequence,
    StatefulAction,
    Transition,
    Tree,
    TreeDefinitionError,
    TreeExecutionError,
    as_event_transitions,
)
from orchestrator.events import TreeTicked
from tests.bt.conftest import act, cond


def _plan_tree():
    return Tree(
        ReactiveSequence(
            cond("PlanFeasible"), Sequence(act("undock"), act("move_base", "RS"), act("dock"), act("move_base", "RRS"))
        ),
        tree_id="PlanManagerTree",
    )


def test_paths_number_siblings_that_share_a_name():
    tree = _plan_tree()
    paths = [n.path for n in tree.nodes()]
    assert paths == [
        "PlanManagerTree/ReactiveSequence",
        "PlanManagerTree/ReactiveSequence/PlanFeasible",
        "PlanManagerTree/ReactiveSequence/Sequence",
        "PlanManagerTree/ReactiveSequence/Sequence/undock",
        "PlanManagerTree/ReactiveSequence/Sequence/move_base[1]",
        "PlanManagerTree/ReactiveSequence/Sequence/dock",
        "PlanManagerTree/ReactiveSequence/Sequence/move_base[2]",
    ]
    assert tree.node("PlanManagerTree/ReactiveSequence/Sequence/move_base[2]").script[-1] is SUCCESS


def test_tick_returns_transitions_in_order_they_happened():
    tree = _plan_tree()
    assert tree.tick() == [
        ("PlanManagerTree/ReactiveSequence/PlanFeasible", "IDLE", "SUCCESS"),
        ("PlanManagerTree/ReactiveSequence/Sequence/undock", "IDLE", "SUCCESS"),
        ("PlanManagerTree/ReactiveSequence/Sequence/move_base[1]", "IDLE", "RUNNING"),
        ("PlanManagerTree/ReactiveSequence/Sequence", "IDLE", "RUNNING"),
        ("PlanManagerTree/ReactiveSequence", "IDLE", "RUNNING"),
    ]
    assert all(isinstance(t, Transition) for t in tree.tick())


def test_tick_without_status_change_returns_empty_list():
    tree = Tree(ReactiveSequence(cond("ok"), act("move", "RRRRS")), tree_id="T")
    assert tree.tick()
    assert tree.tick() == []
    assert tree.tick() == []
    assert tree.tick_count == 3


def test_ticks_are_deterministic():
    def run():
        tree = _plan_tree()
        return [tree.tick() for _ in range(6)]

    assert run() == run()


def test_halt_calls_on_halted_exactly_once_on_every_running_node_and_records_idle():
    a, b, c = act("a", "R"), act("b", "R"), act("c", "S")
    inner = Sequence(c, b)
    root = Parallel(a, inner, Fallback(act("f", "F"), act("g", "R")))
    tree = Tree(root, tree_id="T")
    tree.tick()
    running = tree.running_paths()
    assert running == [
        "T/Parallel",
        "T/Parallel/a",
        "T/Parallel/Sequence",
        "T/Parallel/Sequence/b",
        "T/Parallel/Fallback",
        "T/Parallel/Fallback/g",
    ]
    transitions = tree.halt()
    assert {t.path for t in transitions if t.before == "RUNNING"} == set(running)
    assert all(t.after == "IDLE" for t in transitions)
    assert ("T/Parallel/Sequence/c", "SUCCESS", "IDLE") in transitions
    assert (a.halts, b.halts, tree.node("T/Parallel/Fallback/g").halts) == (1, 1, 1)
    assert c.halts == 0  # completed nodes are reset, not halted
    assert tree.halt() == [] and a.halts == 1
    assert set(tree.statuses().values()) == {"IDLE"}


def test_halt_halts_children_before_their_parent():
    tree = Tree(Sequence(act("a", "R")), tree_id="T")
    tree.tick()
    assert [t.path for t in tree.halt()] == ["T/Sequence/a", "T/Sequence"]


def test_halted_tree_restarts_from_scratch():
    a = act("a", "RS")
    tree = Tree(RecoveryNode(a, act("r")), tree_id="T")
    tree.tick()
    tree.halt()
    tree.tick()
    assert a.starts == 2 and tree.status is SUCCESS and a.status is IDLE


def test_exception_in_a_leaf_is_wrapped_with_its_path():
    class Boom(StatefulAction):
        __slots__ = ()

        def on_start(self):
            raise RuntimeError("motor fault")

    tree = Tree(Sequence(act("ok"), Boom("boom")), tree_id="T")
    with pytest.raises(TreeExecutionError, match="T/Sequence/boom: RuntimeError: motor fault") as info:
        tree.tick()
    assert info.value.path == "T/Sequence/boom"


@pytest.mark.parametrize("bad", [None, IDLE, "SUCCESS", True])
def test_invalid_status_from_a_hook_is_rejected(bad):
    class Bad(StatefulAction):
        __slots__ = ()

        def on_start(self):
            return bad

    with pytest.raises(TreeExecutionError, match="T/Bad"):
        Tree(Bad("Bad"), tree_id="T").tick()


def test_exception_in_on_halted_names_the_node():
    class Stuck(StatefulAction):
        __slots__ = ()

        def on_start(self):
            return RUNNING

        def on_halted(self):
            raise ValueError("brake")

    tree = Tree(Sequence(Stuck("stuck")), tree_id="T")
    tree.tick()
    with pytest.raises(TreeExecutionError, match="T/Sequence/stuck: halt: ValueError: brake"):
        tree.halt()


def test_a_node_cannot_be_in_two_trees_or_twice_in_one():
    a = act("a")
    Tree(Sequence(a))
    with pytest.raises(TreeDefinitionError, match="another tree"):
        Tree(Sequence(a))
    b = act("b")
    with pytest.raises(TreeDefinitionError, match="twice"):
        Tree(Sequence(Sequence(b), Sequence(b)))


def test_names_with_slash_are_allowed_and_escaped_in_paths():
    tree = Tree(Sequence(act("go/left")), tree_id="T")
    assert [n.path for n in tree.nodes()] == ["T/Sequence", "T/Sequence/go%2Fleft"]
    assert tree.node("T/Sequence/go%2Fleft").name == "go/left"


def test_transitions_fit_the_tree_ticked_event():
    tree = _plan_tree()
    event = TreeTicked(mission_id="m1", tick=1, idle_ticks=0, transitions=as_event_transitions(tree.tick()))
    assert event.transitions[0] == ("PlanManagerTree/ReactiveSequence/PlanFeasible", "IDLE", "SUCCESS")
    assert all(type(t) is tuple for t in event.transitions)


def test_status_reflects_last_tick_and_unknown_path_names_it():
    tree = Tree(act("a", "RS"), tree_id="T")
    assert tree.status is IDLE
    tree.tick()
    assert tree.status is RUNNING
    with pytest.raises(KeyError, match="T/nope"):
        tree.node("T/nope")


def test_a_node_outside_a_tree_cannot_be_ticked():
    with pytest.raises(TreeDefinitionError, match="only be ticked or halted inside a Tree"):
        Sequence(act("a")).tick()
