"""Settled-tick skipping: a tick is skipped only while nothing it reads can change."""

from __future__ import annotations

from orchestrator.bt import RUNNING, SUCCESS, Sequence, Tree
from orchestrator.bt.leaves import FunctionAction
from orchestrator.bt.recording import TickRecorder
from orchestrator.events import ActionFinished, OrderAdded, PolicyConfigured
from orchestrator.knowledge.rules import RecoveryRules
from orchestrator.knowledge.world import WorldModel
from orchestrator.mission.context import MissionContext
from orchestrator.mission.state import MissionState
from orchestrator.replay.recorded import RecordedAdapter, RecordedPlanner
from orchestrator.replay.settled import SettledTickRecorder
from orchestrator.store import RecordedEvent


def _finished(at: float) -> RecordedEvent:
    event = ActionFinished("m1", "idmind", "undock", ("idmind",), "SUCCESS")
    return RecordedEvent(1, "mission-m1", 1, event.event_type, 1, {}, {}, at, 0.0, event)


def _undock_start(node):
    node.context.handles[node.path] = node.context.adapter.start("undock", {"r": "idmind"})
    return RUNNING


def _undock_running(node):
    return RUNNING if node.context.poll_finished(node.path) is None else SUCCESS


def _wait_until_4_s(node):
    return SUCCESS if node.now() >= 4.0 else RUNNING  # reads the clock every tick


def _mission(recorder_class):
    adapter = RecordedAdapter("idmind", [_finished(2.0)])
    ctx = MissionContext(
        MissionState("m1", "idmind"),
        WorldModel.lab(),
        adapter,
        RecordedPlanner([]),
        RecoveryRules.load(),
        PolicyConfigured(),
    )
    root = Sequence(
        FunctionAction("Undock", _undock_start, _undock_running),
        FunctionAction("Wait", _wait_until_4_s, _wait_until_4_s),
    )
    tree = Tree(root, context=ctx, clock=adapter.now)
    recorder = TickRecorder("m1", tree) if recorder_class is TickRecorder else recorder_class("m1", tree, ctx, adapter)
    return adapter, recorder


def _run(recorder_class, *, order_at: float | None = None):
    adapter, recorder = _mission(recorder_class)
    events, skipped_at = [], []
    while recorder.tree.status is not SUCCESS:
        before = getattr(recorder, "skipped", 0)
        arrives = order_at is not None and abs(adapter.now() - order_at) < 1e-9
        if arrives and isinstance(recorder, SettledTickRecorder):
            recorder.input_arrived(OrderAdded("m1", {"order_id": "o2"}))
        events.append(recorder.tick())
        if getattr(recorder, "skipped", 0) > before:
            skipped_at.append(round(adapter.now(), 6))
        adapter.advance(0.1)
    return [e for e in events if e is not None], skipped_at


def test_ticks_are_skipped_while_an_action_runs_not_while_the_clock_is_read():
    plain, _ = _run(TickRecorder)
    fast, skipped_at = _run(SettledTickRecorder)
    assert fast == plain
    # Settled from the second tick of the undock until its recorded result at 2.0 s; the wait
    # reads the clock each tick, so none of its ticks is skipped.
    assert skipped_at[0] == 0.2 and skipped_at[-1] == 1.9 and len(skipped_at) == 18
    assert [(e.tick, e.idle_ticks) for e in fast] == [(1, 0), (21, 19), (41, 19)]


def test_an_input_other_than_a_world_report_makes_the_next_tick_run():
    fast, skipped_at = _run(SettledTickRecorder, order_at=1.0)
    assert fast == _run(TickRecorder)[0]
    assert 1.0 not in skipped_at and 1.1 in skipped_at and len(skipped_at) == 17
