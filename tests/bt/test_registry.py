import pytest

from orchestrator.bt import SUCCESS, Condition, InputPort, Registry, Sequence, StatefulAction, TreeDefinitionError
from orchestrator.bt.testing import ScriptedAction, ScriptedCondition


class Ping(StatefulAction):
    __slots__ = ()
    ports = (InputPort("host"),)

    def on_start(self):
        return SUCCESS


def test_registry_starts_with_btcpp_builtins_and_recovery_node():
    reg = Registry()
    for name in [
        "Sequence",
        "ReactiveSequence",
        "SequenceWithMemory",
        "Fallback",
        "ReactiveFallback",
        "Parallel",
        "RecoveryNode",
        "RetryUntilSuccessful",
        "Repeat",
        "Inverter",
        "ForceSuccess",
        "ForceFailure",
        "Timeout",
        "KeepRunningUntilFailure",
        "AlwaysSuccess",
        "AlwaysFailure",
    ]:
        assert name in reg
    assert "SequenceStar" not in reg and "RetryUntilSuccesful" not in reg  # BT.CPP 4 refuses the v3 names
    assert Registry(builtins=False).ids() == []


def test_register_class_under_its_name_or_a_given_id():
    reg = Registry()
    reg.register(Ping)
    reg.register(Ping, "ping_again")
    node = reg.build("ping_again", attrs={"host": "a"})
    assert node.id == "ping_again" and node.name == "ping_again"
    assert reg["Ping"].ports[0].name == "host" and reg["Ping"].kind == "Action"


def test_registry_rejects_duplicates_bad_ids_and_non_leaf_classes():
    reg = Registry()
    reg.register(Ping)
    with pytest.raises(TreeDefinitionError, match="already registered"):
        reg.register_action("Ping", lambda n: SUCCESS)
    with pytest.raises(TreeDefinitionError, match="invalid node id"):
        reg.register_action("bad id", lambda n: SUCCESS)
    with pytest.raises(TreeDefinitionError, match="invalid node id"):
        reg.register_action("SubTree", lambda n: SUCCESS)
    with pytest.raises(TreeDefinitionError, match="not a Condition or StatefulAction"):
        reg.register(Sequence)  # type: ignore[arg-type]
    with pytest.raises(TreeDefinitionError, match="not registered"):
        reg.alias("Old", "Missing")
    with pytest.raises(KeyError, match="'Nope'"):
        reg["Nope"]


def test_register_condition_from_callable():
    reg = Registry()
    reg.register_condition("Charged", lambda n: False)
    node = reg.build("Charged")
    assert isinstance(node, Condition) and node.kind == "Condition"


def test_scripted_leaves_reject_bad_scripts():
    with pytest.raises(TreeDefinitionError, match="'X'"):
        ScriptedAction("a", "SX")
    with pytest.raises(TreeDefinitionError):
        ScriptedCondition("c", "SR")
