"""Behavior-tree engine with BehaviorTree.CPP v4 semantics and XML (see DESIGN.md "Behavior trees").

Public API: build a `Registry`, register leaves, `load_tree(xml, registry)`,
then `tree.tick()` -> list of `Transition`; `save_tree(tree)` writes XML back.
`recording.TickRecorder` turns ticks into TreeTicked events (imported separately).
"""

from orchestrator.bt.controls import (
    Fallback,
    Parallel,
    ReactiveFallback,
    ReactiveSequence,
    RecoveryNode,
    Sequence,
    SequenceWithMemory,
)
from orchestrator.bt.core import (
    FAILURE,
    IDLE,
    RUNNING,
    SUCCESS,
    Status,
    Transition,
    TreeDefinitionError,
    TreeError,
    TreeExecutionError,
    TreeNode,
    TreeXmlError,
)
from orchestrator.bt.decorators import (
    ForceFailure,
    ForceSuccess,
    Inverter,
    KeepRunningUntilFailure,
    Repeat,
    RetryUntilSuccessful,
    Timeout,
)
from orchestrator.bt.leaves import (
    AlwaysFailure,
    AlwaysSuccess,
    Condition,
    FunctionAction,
    FunctionCondition,
    LeafNode,
    StatefulAction,
)
from orchestrator.bt.ports import BidirectionalPort, Blackboard, InputPort, OutputPort, Port
from orchestrator.bt.registry import NodeSpec, Registry
from orchestrator.bt.tree import SubTree, Tree, TreeSlot, as_event_transitions
from orchestrator.bt.xml import load_root, load_tree, load_tree_file, save_tree, tree_nodes_model

__all__ = [
    "FAILURE",
    "IDLE",
    "RUNNING",
    "SUCCESS",
    "AlwaysFailure",
    "AlwaysSuccess",
    "BidirectionalPort",
    "Blackboard",
    "Condition",
    "Fallback",
    "ForceFailure",
    "ForceSuccess",
    "FunctionAction",
    "FunctionCondition",
    "InputPort",
    "Inverter",
    "KeepRunningUntilFailure",
    "LeafNode",
    "NodeSpec",
    "OutputPort",
    "Parallel",
    "Port",
    "ReactiveFallback",
    "ReactiveSequence",
    "RecoveryNode",
    "Registry",
    "Repeat",
    "RetryUntilSuccessful",
    "Sequence",
    "SequenceWithMemory",
    "StatefulAction",
    "Status",
    "SubTree",
    "Timeout",
    "Transition",
    "Tree",
    "TreeDefinitionError",
    "TreeError",
    "TreeExecutionError",
    "TreeNode",
    "TreeSlot",
    "TreeXmlError",
    "as_event_transitions",
    "load_root",
    "load_tree",
    "load_tree_file",
    "save_tree",
    "tree_nodes_model",
]
