import json

from orchestrator.bt import Parallel, ReactiveSequence, Tree
from orchestrator.bt.recording import TickRecorder
from orchestrator.events import decode_event, encode_event
from tests.bt.conftest import act, cond


def test_quiet_ticks_are_folded_into_the_next_event():
    tree = Tree(ReactiveSequence(cond("ok"), act("move", "RRRS")), tree_id="T")
    rec = TickRecorder("m1", tree)
    events = [rec.tick() for _ in range(4)]
    assert events[1] is None and events[2] is None
    first, last = events[0], events[3]
    assert (first.tick, first.idle_ticks) == (1, 0)
    assert (last.tick, last.idle_ticks) == (4, 2)
    assert ("T/ReactiveSequence/move", "RUNNING", "SUCCESS") in last.transitions


def test_flush_carries_trailing_quiet_ticks_and_halt_is_recorded():
    tree = Tree(Parallel(act("a", "R"), act("b", "R")), tree_id="T")
    rec = TickRecorder("m1", tree)
    rec.tick()
    rec.tick()
    rec.tick()
    assert rec.pending_quiet_ticks == 2
    flushed = rec.flush()
    assert flushed.transitions == () and flushed.idle_ticks == 2 and rec.flush() is None
    halted = rec.halt()
    assert [t[2] for t in halted.transitions] == ["IDLE", "IDLE", "IDLE"]
    assert halted.tick == flushed.tick == 3 and halted.idle_ticks == 0


def test_tick_events_survive_the_event_codec():
    tree = Tree(act("a", "RS"), tree_id="T")
    event = TickRecorder("m1", tree).tick()
    kind, version, text = encode_event(event)
    assert decode_event(kind, version, json.loads(text), position=1) == event
