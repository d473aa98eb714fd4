"""Shared helpers for the behavior-tree tests."""

from __future__ import annotations

import pytest

from orchestrator.bt import Tree
from orchestrator.bt.testing import ScriptedAction, ScriptedCondition


def act(name: str, script: str = "S") -> ScriptedAction:
    return ScriptedAction(name, script)


def cond(name: str, script: str = "S") -> ScriptedCondition:
    return ScriptedCondition(name, script)


def statuses(*nodes) -> list[str]:
    return [n.status.name for n in nodes]


@pytest.fixture
def make_tree():
    def make(root, **kw) -> Tree:
        return Tree(root, tree_id="T", **kw)

    return make
