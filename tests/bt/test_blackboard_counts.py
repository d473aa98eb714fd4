"""Retry counts of RecoveryNode and RetryUntilSuccessful may come from the blackboard (`{key}`)."""

from __future__ import annotations

import pytest

from orchestrator.bt import FAILURE, SUCCESS, Blackboard, Registry, Status, TreeExecutionError, load_tree, save_tree

XML = """<root BTCPP_format="4">
  <BehaviorTree ID="T">
    <RecoveryNode number_of_retries="{replans}">
      <RetryUntilSuccessful num_attempts="{attempts}">
        <Work/>
      </RetryUntilSuccessful>
      <Fix/>
    </RecoveryNode>
  </BehaviorTree>
</root>"""


class _Script:
    """Statuses to return, one per tick, from a registered action."""

    def __init__(self, script: str) -> None:
        self.script = list(script)
        self.ticks = 0

    def __call__(self, node) -> Status:
        self.ticks += 1
        return SUCCESS if self.script.pop(0) == "S" else FAILURE


def _tree(work_script: str, fix_script: str, board: dict):
    reg = Registry()
    work, fix = _Script(work_script), _Script(fix_script)
    reg.register_action("Work", work)
    reg.register_action("Fix", fix)
    return load_tree(XML, reg, blackboard=Blackboard(board)), work, fix


def test_counts_are_read_from_the_blackboard_when_the_node_starts():
    # attempts=2: Work fails twice -> RetryUntilSuccessful fails -> Fix -> retried; replans=1 -> FAILURE
    tree, work, fix = _tree("FFFF", "SS", {"replans": 1, "attempts": 2})
    tree.tick()
    assert tree.status.name == "FAILURE"
    assert work.ticks == 4 and fix.ticks == 1


def test_a_larger_policy_gives_more_attempts():
    tree, work, fix = _tree("FFFFFS", "SS", {"replans": 2, "attempts": 2})
    tree.tick()
    assert tree.status.name == "SUCCESS"
    assert work.ticks == 6 and fix.ticks == 2


def test_missing_or_bad_entry_is_an_error_naming_the_node_and_key():
    tree, _, _ = _tree("S", "S", {"attempts": 2})
    with pytest.raises(TreeExecutionError, match="replans"):
        tree.tick()
    tree, _, _ = _tree("S", "S", {"replans": "many", "attempts": 2})
    with pytest.raises(TreeExecutionError, match="not an integer"):
        tree.tick()


def test_references_round_trip_through_save():
    tree, _, _ = _tree("S", "S", {"replans": 1, "attempts": 2})
    saved = save_tree(tree, model=False)
    assert 'number_of_retries="{replans}"' in saved and 'num_attempts="{attempts}"' in saved
