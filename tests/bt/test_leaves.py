import pytest

from orchestrator.bt import (
    FAILURE,
    RUNNING,
    SUCCESS,
    Blackboard,
    Condition,
    InputPort,
    OutputPort,
    Registry,
    Sequence,
    StatefulAction,
    Tree,
    TreeDefinitionError,
    TreeExecutionError,
)
from orchestrator.bt.testing import ManualClock


class Move(StatefulAction):
    """Moves for `steps` ticks, then writes where it arrived."""

    __slots__ = ("left", "log")
    registration_id = "Move"
    ports = (InputPort("goal"), InputPort("steps", int, 2), OutputPort("arrived"))

    def __init__(self, name=None, *, ports=None, id=None):
        super().__init__(name, ports=ports, id=id)
        self.left = 0
        self.log = []

    def on_start(self):
        self.log.append(("start", self.get_input("goal")))
        self.left = self.get_input("steps")
        return RUNNING

    def on_running(self):
        self.left -= 1
        if self.left:
            return RUNNING
        self.set_output("arrived", self.get_input("goal"))
        return SUCCESS

    def on_halted(self):
        self.log.append(("halted",))


class Charged(Condition):
    __slots__ = ()
    registration_id = "Charged"
    ports = (InputPort("min", float, 0.2),)

    def check(self):
        return self.context["battery"] >= self.get_input("min")


def test_stateful_action_calls_on_start_then_on_running_and_writes_output():
    move = Move(ports={"goal": "dock", "steps": "2", "arrived": "{where}"})
    tree = Tree(move, tree_id="T")
    tree.tick()
    tree.tick()
    assert tree.status is RUNNING
    tree.tick()
    assert tree.status is SUCCESS and tree.blackboard["where"] == "dock"
    assert move.log == [("start", "dock")]
    assert tree.writes == 1  # counted for a replay that skips ticks which change nothing


def test_input_port_reads_blackboard_reference_and_converts_strings():
    move = Move(ports={"goal": "{target}", "steps": "{n}", "arrived": "{=}"})
    tree = Tree(move, blackboard=Blackboard({"target": "ws_1", "n": "1"}))
    tree.tick()
    tree.tick()
    assert tree.status is SUCCESS and move.log == [("start", "ws_1")]
    assert tree.blackboard["arrived"] == "ws_1"


def test_default_port_value_used_when_port_absent():
    cond = Charged()
    tree = Tree(cond, context={"battery": 0.1})
    tree.tick()
    assert tree.status is FAILURE
    tree.context["battery"] = 0.5
    tree.tick()
    assert tree.status is SUCCESS


def test_missing_blackboard_entry_is_an_error_naming_node_and_key():
    tree = Tree(Sequence(Move(ports={"goal": "{target}"})), tree_id="T")
    with pytest.raises(TreeExecutionError, match=r"T/Sequence/Move: input port 'goal'.*'target'"):
        tree.tick()


def test_unconnected_output_port_is_an_error_when_written():
    tree = Tree(Move(ports={"goal": "a", "steps": "1"}), tree_id="T")
    tree.tick()
    with pytest.raises(TreeExecutionError, match="output port 'arrived' is not connected"):
        tree.tick()


@pytest.mark.parametrize(
    "ports, message",
    [
        ({"goal": "a", "speed": "3"}, "unknown port 'speed'"),
        ({}, "required input port 'goal' missing"),
        ({"goal": "a", "steps": "two"}, "'steps'='two' is not a valid int"),
        ({"goal": "a", "arrived": "here"}, "output port 'arrived' needs a {key}"),
    ],
)
def test_bad_port_values_are_rejected_at_construction(ports, message):
    with pytest.raises(TreeDefinitionError, match=message.replace("{", r"\{").replace("}", r"\}")):
        Move(ports=ports)


def test_condition_returning_non_bool_is_an_error():
    class Bad(Condition):
        __slots__ = ()

        def check(self):
            return "yes"

    with pytest.raises(TreeExecutionError, match="not a bool"):
        Tree(Bad(), tree_id="T").tick()


def test_callable_action_gets_node_with_context_clock_and_ports():
    calls = []
    reg = Registry()

    def start(node):
        calls.append((node.get_input("r"), node.context, node.now()))
        return RUNNING

    reg.register_action(
        "undock", start, lambda node: SUCCESS, lambda node: calls.append("halted"), ports=[InputPort("r")]
    )
    node = reg.build("undock", attrs={"r": "idmind"})
    tree = Tree(node, context="robot-adapter", clock=ManualClock(3.0))
    tree.tick()
    tree.halt()
    assert calls == [("idmind", "robot-adapter", 3.0), "halted"]


def test_action_that_runs_without_on_running_is_an_error():
    reg = Registry()
    reg.register_action("wait", lambda node: RUNNING)
    tree = Tree(reg.build("wait"), tree_id="T")
    tree.tick()
    with pytest.raises(TreeExecutionError, match="T/wait: returned RUNNING but has no on_running"):
        tree.tick()


def test_leaf_without_clock_cannot_read_time():
    reg = Registry()
    reg.register_action("timed", lambda node: SUCCESS if node.now() > 0 else FAILURE)
    with pytest.raises(TreeExecutionError, match="no clock"):
        Tree(reg.build("timed")).tick()


def test_port_default_may_name_a_blackboard_entry():
    class Goto(StatefulAction):
        __slots__ = ()
        ports = (InputPort("goal", default="{current_goal}"),)

        def on_start(self):
            return SUCCESS if self.get_input("goal") == "dock" else FAILURE

    tree = Tree(Goto(), blackboard=Blackboard({"current_goal": "dock"}))
    tree.tick()
    assert tree.status is SUCCESS
    with pytest.raises(TreeExecutionError, match="blackboard has no entry 'current_goal'"):
        Tree(Goto()).tick()
