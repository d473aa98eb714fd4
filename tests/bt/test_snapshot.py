"""Tree.snapshot() / Tree.restore(): a restored fresh copy ticks exactly as the original from that point."""

from __future__ import annotations

import json

import pytest

from orchestrator.bt import Blackboard, Registry, TreeExecutionError, TreeSlot, load_root, load_tree
from orchestrator.bt.testing import ManualClock, ScriptedAction, ScriptedCondition

SCRIPTS = {"a": "RRSF", "b": "SRRFS", "c": "FRS", "d": "RRRRS", "e": "SFRRS"}
CONDITIONS = {"ok": "SSFSSF", "go": "FSSSFS"}

TREES = {
    "sequences": """
      <Sequence>
        <Script code="n := 0"/>
        <ReactiveSequence><ok/><AsyncSequence><a/><b _onSuccess="n += 1"/></AsyncSequence></ReactiveSequence>
        <Fallback><c/><SequenceWithMemory><d/><e/></SequenceWithMemory></Fallback>
      </Sequence>""",
    "parallel": """
      <Parallel success_count="2" failure_count="2">
        <RetryUntilSuccessful num_attempts="3"><c/></RetryUntilSuccessful>
        <Repeat num_cycles="2"><a/></Repeat>
        <ParallelAll max_failures="2"><b/><d/><Sleep msec="250"/></ParallelAll>
      </Parallel>""",
    "branches": """
      <Sequence>
        <Script code="mode := 'fast'; k := 0"/>
        <IfThenElse><go/><a/><b/></IfThenElse>
        <WhileDoElse><ok/><d/><e/></WhileDoElse>
        <Switch2 variable="{mode}" case_1="slow" case_2="fast"><a/><c/><b/></Switch2>
        <TryCatch><e/><c/><Script code="k += 10"/></TryCatch>
      </Sequence>""",
    "decorators": """
      <Sequence>
        <Script code="i := 0"/>
        <Timeout msec="300"><d/></Timeout>
        <Delay delay_msec="150"><a/></Delay>
        <RunOnce then_skip="false"><b/></RunOnce>
        <Precondition if="i &lt; 3" else="SUCCESS"><e _post="i += 1"/></Precondition>
        <KeepRunningUntilFailure><c/></KeepRunningUntilFailure>
      </Sequence>""",
    "scripts_and_updates": """
      <ReactiveFallback>
        <Sequence>
          <Script code="x := 1; y := x * 2 + 1" _skipIf="done == 1"/>
          <SkipUnlessUpdated entry="{x}"><a _while="x &lt; 5"/></SkipUnlessUpdated>
          <WasEntryUpdated entry="{y}"/>
          <ScriptCondition code="y &gt; 100"/>
        </Sequence>
        <LoopInt queue="1;2;3" value="{item}"><Sequence><b/><Script code="x := item"/></Sequence></LoopInt>
        <WaitValueUpdate entry="{item}"><d/></WaitValueUpdate>
      </ReactiveFallback>""",
    "recovery_and_subtree": """
      <RecoveryNode number_of_retries="{retries}">
        <SubTree ID="Work" target="{goal}"/>
        <Sequence><e/><SetBlackboard value="again" output_key="goal"/></Sequence>
      </RecoveryNode>""",
    "slot": """
      <Sequence><ok/><Plan/></Sequence>""",
}
WORK = '<BehaviorTree ID="Work"><Sequence><c/><a/><UnsetBlackboard key="target"/></Sequence></BehaviorTree>'
PLAN = """<root BTCPP_format="4"><BehaviorTree ID="PlanTree">
  <Sequence><a/><Parallel success_count="-1"><b/><d/></Parallel><Script code="done := 1"/></Sequence>
</BehaviorTree></root>"""


def _registry() -> Registry:
    reg = Registry()
    for name, script in SCRIPTS.items():
        reg.register(_leaf(ScriptedAction, script), name)
    for name, script in CONDITIONS.items():
        reg.register(_leaf(ScriptedCondition, script), name)
    reg.register(TreeSlot, "Plan")
    return reg


def _leaf(base: type, script: str) -> type:
    def __init__(self, name=None, *, ports=None, id=None):
        base.__init__(self, name, script)
        self.id = id or self.id
        self.name = name or self.id

    return type(f"Scripted_{script}", (base,), {"__slots__": (), "__init__": __init__})


def _fresh(key: str) -> tuple:
    reg = _registry()
    xml = (
        f'<root BTCPP_format="4" main_tree_to_execute="T"><BehaviorTree ID="T">{TREES[key]}</BehaviorTree>{WORK}</root>'
    )
    clock = ManualClock()
    tree = load_tree(xml, reg, clock=clock, blackboard=Blackboard({"retries": 2, "goal": "dock", "done": 0}))
    for node in tree.nodes():
        if isinstance(node, TreeSlot):
            node.install(load_root(PLAN, reg)[1])
    return tree, clock


def _step(tree, clock) -> tuple:
    transitions = tree.tick()
    clock.advance(0.1)
    return transitions, tree.last_status, tree.statuses()


TICKS = 14


@pytest.mark.parametrize("key", list(TREES))
def test_restored_copy_ticks_as_the_original_from_every_tick(key):
    original, clock = _fresh(key)
    reference = [_step(original, clock) for _ in range(TICKS)]
    assert len({r[1] for r in reference}) > 1 or key == "slot"  # the run goes through several statuses
    for k in range(TICKS):
        run, run_clock = _fresh(key)
        for _ in range(k):
            _step(run, run_clock)
        snap = json.loads(json.dumps(run.snapshot()))  # JSON round trip: only plain data survives
        copy, copy_clock = _fresh(key)
        copy_clock.now = run_clock.now
        copy.restore(snap)
        assert copy.statuses() == run.statuses()
        assert copy.tick_count == run.tick_count == k
        for i in range(k, TICKS):
            assert _step(copy, copy_clock) == reference[i], f"{key}: restored after tick {k}, tick {i + 1} differs"


def test_snapshot_carries_slot_xml_blackboards_and_memory():
    tree, _clock = _fresh("slot")
    tree.tick()
    snap = tree.snapshot()
    assert snap["slots"]["T/Sequence/Plan"].startswith('<root BTCPP_format="4" main_tree_to_execute="InstalledTree">')
    assert snap["nodes"]["T/Sequence/Plan/Sequence/a"]["memory"] == {"pos": 1, "ticks": 1, "starts": 1, "halts": 0}
    tree2, _ = _fresh("recovery_and_subtree")
    tree2.tick()
    boards = tree2.snapshot()["blackboards"]
    assert boards[""]["entries"]["retries"] == 2 and "T/RecoveryNode/Work" in boards


def test_restore_into_another_shape_names_the_path():
    tree, _ = _fresh("sequences")
    tree.tick()
    snap = tree.snapshot()
    other, _ = _fresh("parallel")
    with pytest.raises(TreeExecutionError, match="snapshot has a node here"):
        other.restore(snap)
    snap["nodes"]["T/Sequence/Fallback/c"]["id"] = "d"
    fresh, _ = _fresh("sequences")
    with pytest.raises(TreeExecutionError, match="T/Sequence/Fallback/c: the snapshot has a d here"):
        fresh.restore(snap)


def test_values_that_are_not_json_are_refused_naming_the_entry():
    tree, _ = _fresh("sequences")
    tree.blackboard.set("pose", object())
    with pytest.raises(TreeExecutionError, match="entry 'pose'"):
        tree.snapshot()
