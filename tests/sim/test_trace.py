import pytest

from orchestrator.events import ActionFinished, ActionStarted, InventoryChanged, ObservationRecorded, encode_event
from sim.trace import TraceError, TraceRecord, TraceWriter, parse_trace, read_trace, to_events
from tests.sim.simkit import lab_adapter, run_to_end


def traced_run(name="case_4_1"):
    adapter = lab_adapter(name, trace=True)
    for action, args in [
        ("undock", {"r": "idmind"}),
        ("move_base", {"source": "dock", "destination": "workstation_2", "r": "idmind"}),
        ("wait_until_loading", {"l": "workstation_2", "o": "box_1", "r": "idmind"}),
    ]:
        run_to_end(adapter, adapter.start(action, args))
    return adapter.fleet.trace


def test_trace_lines_round_trip_and_floats_are_rounded():
    writer = TraceWriter()
    writer.emit(1.23456789, "pose", robot="r", x=-0.00001, y=2.0, theta=0.5, battery=1.0, localised=True, docked=False)
    text = writer.dumps()
    assert text == (
        '{"battery":1.0,"docked":false,"kind":"pose","localised":true,"robot":"r",'
        '"t":1.2346,"theta":0.5,"x":0.0,"y":2.0}\n'
    )
    (record,) = parse_trace(text.splitlines())
    assert record == TraceRecord(
        1.2346,
        "pose",
        {"battery": 1.0, "docked": False, "localised": True, "robot": "r", "theta": 0.5, "x": 0.0, "y": 2.0},
    )


def test_a_run_traces_poses_paths_actions_and_inventory():
    trace = traced_run()
    kinds = [r.kind for r in trace.records]
    assert kinds[0] == "meta" and {"pose", "path", "action_started", "action_finished", "inventory"} <= set(kinds)
    loaded = [r.data for r in trace.records if r.kind == "inventory"]
    assert loaded == [{"component": "box_ws2_01", "type": "box", "location": "idmind", "previous": "workstation_2"}]
    times = [r.t for r in trace.records]
    assert times == sorted(times)


def test_trace_records_become_log_events_on_their_streams():
    events = to_events(traced_run().records, mission_id="m1")
    by_type = {}
    for e in events:
        by_type.setdefault(type(e.event), []).append(e)
        encode_event(e.event)  # every payload is JSON-serialisable
    started = by_type[ActionStarted][1]
    assert started.stream_id == "mission-m1" and started.event.args == ("dock", "workstation_2", "idmind")
    finished = by_type[ActionFinished][-1]
    assert finished.event.action == "wait_until_loading" and finished.event.status == "SUCCESS"
    (change,) = by_type[InventoryChanged]
    assert change.stream_id == "world" and change.event.location == "idmind"
    assert change.event.previous_location == "workstation_2"
    poses = [e for e in by_type[ObservationRecorded] if e.event.kind == "pose"]
    assert poses and all(e.stream_id == "robot-idmind" for e in poses)
    assert [e.sim_time for e in events] == sorted(e.sim_time for e in events)


def test_failed_action_keeps_its_failure_kind_in_the_event():
    adapter = lab_adapter("case_4_1", trace=True)
    run_to_end(adapter, adapter.start("wait_until_loading", {"l": "dock", "o": "box_1", "r": "idmind"}))
    (finished,) = [e.event for e in to_events(adapter.fleet.trace.records) if isinstance(e.event, ActionFinished)]
    assert (finished.status, finished.failure_kind) == ("FAILURE", "HumanRobotInteractionFailures")


@pytest.mark.parametrize(
    "line, needle",
    [
        ("{not json", "t.jsonl:2: not JSON"),
        ('{"t": 1}', "t.jsonl:2: a trace record is an object with 't' and 'kind'"),
        ('{"t": 1, "kind": "dance"}', "t.jsonl:2: unknown record kind 'dance'"),
        ('{"t": "soon", "kind": "pose"}', "t.jsonl:2: field 't' must be a number"),
    ],
)
def test_malformed_trace_names_file_and_line(tmp_path, line, needle):
    path = tmp_path / "t.jsonl"
    path.write_text('{"t": 0, "kind": "fault", "type": "x"}\n' + line + "\n", encoding="utf-8")
    with pytest.raises(TraceError, match=needle):
        read_trace(path)


def test_missing_trace_file_is_a_clear_error(tmp_path):
    with pytest.raises(TraceError, match="cannot read trace"):
        read_trace(tmp_path / "absent.jsonl")
