import pytest

from orchestrator.bt import Blackboard, InputPort
from orchestrator.bt.ports import blackboard_key, to_bool


def test_child_blackboard_remaps_keys_to_parent():
    parent = Blackboard({"goal": "dock"})
    child = Blackboard({"speed": 3}, parent=parent, remap={"target": "goal"})
    assert child["target"] == "dock"
    child["target"] = "ws_1"
    assert parent["goal"] == "ws_1"
    assert child["speed"] == 3 and "speed" not in parent
    assert "goal" not in child  # not remapped, not autoremapped


def test_autoremap_shares_unknown_keys_with_parent_and_at_names_root():
    root = Blackboard({"battery": 0.9})
    mid = Blackboard(parent=root, autoremap=True)
    leaf = Blackboard({"local": 1}, parent=mid)
    assert mid["battery"] == 0.9
    mid["new"] = "x"
    assert root["new"] == "x"
    assert leaf["@battery"] == 0.9
    leaf["@flag"] = True
    assert root["flag"] is True and list(leaf.keys()) == ["local"]


def test_missing_key_error_names_it_and_default_is_returned():
    bb = Blackboard()
    with pytest.raises(KeyError, match="'pose'"):
        bb["pose"]
    assert bb.get("pose", None) is None


def test_remap_without_parent_is_rejected():
    with pytest.raises(ValueError):
        Blackboard(remap={"a": "b"})


@pytest.mark.parametrize("text, key", [("{a}", "a"), ("{ a }", " a "), ("a", None), ("{=}", "="), ("{", None)])
def test_blackboard_key_parses_references(text, key):
    assert blackboard_key(text) == key


def test_port_conversion_and_booleans():
    assert InputPort("n", int).convert("4") == 4
    assert InputPort("b", bool).convert("true") is True
    assert to_bool("0") is False
    with pytest.raises(ValueError):
        to_bool("maybe")
    assert InputPort("x", float).groot_type == "double"
    assert InputPort("y", lambda s: s.upper()).groot_type == "std::string"
