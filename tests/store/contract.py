"""The event-store contract, written once; each backend's test module subclasses it with `make_store`."""

from __future__ import annotations

import json
import math
import threading
from dataclasses import dataclass, field
from typing import Any

import pytest
import sqlalchemy as sa

from orchestrator.errors import (
    ConcurrencyError,
    ConfigurationError,
    EventDecodingError,
    EventEncodingError,
    StreamEnded,
)
from orchestrator.events import (
    Event,
    MissionAborted,
    MissionCompleted,
    ObservationRecorded,
    WorkerHeartbeat,
    register,
    upcaster,
)
from orchestrator.store import ANY_VERSION, NO_STREAM, EventStore, NewEvent, StreamAppend


@register
@dataclass(frozen=True, slots=True)
class ContractPinged(Event):
    """Test event, schema v2: v1 had `name` only; v2 split it into `robot` and `count`."""

    schema_version = 2
    robot: str
    count: int
    tags: tuple[str, ...] = ()


@upcaster("ContractPinged", 1)
def _pinged_v1_to_v2(payload: dict[str, Any]) -> dict[str, Any]:
    robot, _, count = payload.pop("name").partition(":")
    return {"robot": robot, "count": int(count or 0), **payload}


@register
@dataclass(frozen=True, slots=True)
class ContractNoted(Event):
    text: str
    extra: dict[str, Any] = field(default_factory=dict)


def ping(i: int, robot: str = "idmind") -> ContractPinged:
    return ContractPinged(robot=robot, count=i, tags=("a", "b"))


def insert_raw(store: EventStore, **row: Any) -> None:
    """Write a row behind the store's back, as an old or foreign writer would have."""
    defaults = {
        "stream_id": "raw",
        "stream_version": 1,
        "schema_version": 1,
        "metadata": "{}",
        "command_id": None,
        "sim_time": None,
        "recorded_at": 0.0,
    }
    defaults.update(row)
    defaults["position"] = store.last_position() + 1
    cast = "CAST(:payload AS JSONB)" if store.dialect_name == "postgresql" else ":payload"
    mcast = "CAST(:metadata AS JSONB)" if store.dialect_name == "postgresql" else ":metadata"
    with store.engine.begin() as conn:
        conn.execute(
            sa.text(
                "INSERT INTO events (position, stream_id, stream_version, event_type, "
                "schema_version, payload, metadata, command_id, sim_time, recorded_at) VALUES "
                f"(:position, :stream_id, :stream_version, :event_type, :schema_version, {cast}, "
                f"{mcast}, :command_id, :sim_time, :recorded_at)"
            ),
            defaults,
        )


class StoreContract:
    """Behaviour every EventStore must have: the SQL backends and the replay's MemoryLog."""

    @pytest.fixture
    def store(self):
        store = self.make_store()
        yield store
        store.close()

    def make_store(self) -> EventStore:  # pragma: no cover - overridden
        raise NotImplementedError

    def test_append_returns_consecutive_positions_and_versions(self, store):
        assert store.append("mission-a", [ping(1), ping(2)], NO_STREAM) == [1, 2]
        assert store.append("mission-b", [ping(3)], NO_STREAM) == [3]
        assert store.append("mission-a", [ping(4)], 2) == [4]
        versions = [(r.stream_version, r.event.count) for r in store.read_stream("mission-a")]
        assert versions == [(1, 1), (2, 2), (3, 4)]
        assert store.stream_version("mission-a") == 3
        assert store.stream_version("mission-none") == NO_STREAM

    def test_read_all_is_in_position_order_with_limit(self, store):
        for i in range(10):
            store.append(f"robot-{i % 3}", [ping(i)], ANY_VERSION)
        everything = store.read_all()
        assert [r.position for r in everything] == list(range(1, 11))
        page = store.read_all(4, limit=3)
        assert [r.position for r in page] == [4, 5, 6]
        assert [r.event.count for r in page] == [3, 4, 5]
        assert store.read_all(11) == []
        assert [r.position for r in store.read_all(9, limit=1_000)] == [9, 10]  # a page past the end
        assert store.read_all(2**63 - 1, limit=1_000) == []  # from the last position there can be
        # Positions start at 1: a read from below holds as many as one from 1 (a window from 0 held one fewer).
        assert [r.position for r in store.read_all(0, limit=3)] == [1, 2, 3]
        assert [r.position for r in store.read_all(-5, limit=1)] == [1]
        assert store.read_all(1, limit=0) == []
        with pytest.raises(ConfigurationError, match="limit -1"):
            store.read_all(1, limit=-1)

    def test_read_stream_from_version(self, store):
        store.append("mission-a", [ping(i) for i in range(5)], NO_STREAM)
        assert [r.stream_version for r in store.read_stream("mission-a", 3)] == [3, 4, 5]

    def test_envelope_carries_metadata_and_sim_time(self, store):
        store.append(
            "mission-m1",
            [ping(1), NewEvent(ping(2), sim_time=7.5, causation_id=1)],
            NO_STREAM,
            command_id="cmd-1",
            correlation_id="m1",
            sim_time=2.0,
        )
        first, second = store.read_stream("mission-m1")
        assert first.sim_time == 2.0 and second.sim_time == 7.5
        assert first.metadata == {"correlation_id": "m1", "command_id": "cmd-1"}
        assert second.causation_id == 1 and second.correlation_id == "m1"
        assert first.event_type == "ContractPinged" and first.schema_version == 2
        assert first.event == ping(1)  # tuples come back as tuples

    def test_wrong_expected_version_raises_and_writes_nothing(self, store):
        store.append("mission-a", [ping(1)], NO_STREAM)
        with pytest.raises(ConcurrencyError) as caught:
            store.append("mission-a", [ping(2), ping(3)], NO_STREAM)
        assert caught.value.stream_id == "mission-a"
        assert (caught.value.expected, caught.value.actual) == (0, 1)
        assert "mission-a" in str(caught.value) and "expected version 0" in str(caught.value)
        assert "actual version 1" in str(caught.value)
        with pytest.raises(ConcurrencyError):
            store.append("mission-a", [ping(2)], 5)
        assert store.last_position() == 1

    def test_same_command_id_returns_first_positions_and_writes_nothing(self, store):
        first = store.append("mission-a", [ping(1), ping(2)], NO_STREAM, command_id="goal-7")
        store.append("mission-b", [ping(3)], NO_STREAM)
        # A retried command, even with a stale expected version, is answered, not re-applied.
        again = store.append("mission-a", [ping(1), ping(2)], NO_STREAM, command_id="goal-7")
        assert again == first == [1, 2]
        assert store.last_position() == 3
        assert store.stream_version("mission-a") == 2

    def test_an_item_that_is_not_an_event_fails_before_anything_is_written(self, store):
        store.append("mission-a", [ping(1)], NO_STREAM)
        with pytest.raises(EventEncodingError, match="not an Event"):
            store.append("mission-a", [ping(2), {"robot": "r"}], 1)  # type: ignore[list-item]
        assert store.last_position() == 1

    def test_empty_append_writes_nothing(self, store):
        assert store.append("mission-a", [], NO_STREAM) == []
        assert store.last_position() == 0

    def test_catalogue_event_round_trips(self, store):
        event = ObservationRecorded("idmind", "pose", {"x": 1.5, "y": -2.0, "nested": [1, 2]})
        store.append("robot-idmind", [event, WorkerHeartbeat("w1", ("m1", "m2"))], NO_STREAM)
        first, second = store.read_all()
        assert first.event == event
        assert second.event == WorkerHeartbeat("w1", ("m1", "m2"))

    def test_stream_ids_and_stats(self, store):
        store.append("mission-a", [ping(1), ping(2)], NO_STREAM)
        store.append("mission-b_x", [ping(3)], NO_STREAM)
        store.append("robot-idmind", [ContractNoted("n")], NO_STREAM)
        assert store.stream_ids("mission-") == ["mission-a", "mission-b_x"]
        assert store.stream_ids("mission-b_") == ["mission-b_x"]
        assert store.stream_ids("mission-b%") == []
        stats = store.stats()
        assert (stats.events, stats.streams, stats.last_position) == (4, 3, 4)
        assert stats.by_type == {"ContractNoted": 1, "ContractPinged": 3}
        assert stats.by_stream_kind == {"mission": 3, "robot": 1}

    # -- several streams in one transaction ------------------------------------

    def test_append_batch_writes_streams_in_one_go_with_positions_per_item(self, store):
        store.append("world", [ping(0)], NO_STREAM)
        got = store.append_batch(
            [
                StreamAppend("mission-a", NO_STREAM, [ping(1), ping(2)]),
                ("robot-r1", NO_STREAM, [NewEvent(ping(3), sim_time=4.0)]),
                ("world", 1, [ping(4)]),
            ],
            correlation_id="a",
            sim_time=1.0,
        )
        assert got == [[2, 3], [4], [5]]
        assert [(r.stream_id, r.stream_version, r.sim_time) for r in store.read_all(2)] == [
            ("mission-a", 1, 1.0),
            ("mission-a", 2, 1.0),
            ("robot-r1", 1, 4.0),
            ("world", 2, 1.0),
        ]
        assert {r.correlation_id for r in store.read_all(2)} == {"a"}

    def test_append_batch_failing_in_a_later_stream_leaves_the_earlier_ones_unwritten(self, store):
        store.append("robot-r1", [ping(0)], NO_STREAM)
        with pytest.raises(ConcurrencyError) as caught:
            store.append_batch([("mission-a", NO_STREAM, [ping(1), ping(2)]), ("robot-r1", NO_STREAM, [ping(3)])])
        assert caught.value.stream_id == "robot-r1"
        assert store.read_stream("mission-a") == [] and store.last_position() == 1
        with pytest.raises(EventEncodingError, match="not an Event"):
            store.append_batch([("mission-a", NO_STREAM, [ping(1)]), ("robot-r1", 1, [ping(2), "no"])])  # type: ignore[list-item]
        assert store.last_position() == 1
        # and once it fits, every stream is written
        assert store.append_batch([("mission-a", NO_STREAM, [ping(1)]), ("robot-r1", 1, [ping(2)])]) == [[2], [3]]

    def test_append_batch_with_a_command_id_writes_once(self, store):
        items = [("mission-a", NO_STREAM, [ping(1)]), ("mission-b", NO_STREAM, [ping(2), ping(3)])]
        first = store.append_batch(items, command_id="tick-1")
        store.append("mission-a", [ping(4)], 1)
        again = store.append_batch(items, command_id="tick-1")  # stale versions: answered, not re-applied
        assert again == first == [[1], [2, 3]]
        assert store.last_position() == 4
        assert {r.command_id for r in store.read_all() if r.position < 4} == {"tick-1"}

    def test_append_batch_refuses_a_stream_given_twice_and_skips_empty_items(self, store):
        with pytest.raises(ConfigurationError, match="'mission-a' appears twice"):
            store.append_batch([("mission-a", NO_STREAM, [ping(1)]), ("mission-a", 1, [ping(2)])])
        assert store.append_batch([("mission-a", 7, []), ("mission-b", NO_STREAM, [ping(1)])]) == [[], [1]]
        assert store.append_batch([("mission-c", 3, [])]) == [[]]
        assert store.last_position() == 1

    # -- a stream that has ended ------------------------------------------------

    def test_an_ended_stream_accepts_nothing_more(self, store):
        store.append("mission-m1", [ping(1), MissionCompleted("m1", ("box_1",))], NO_STREAM)
        for attempt in ([ping(2)], [MissionAborted("m1", "late")], [MissionCompleted("m1")]):
            for expected in (ANY_VERSION, 2):
                with pytest.raises(StreamEnded) as caught:
                    store.append("mission-m1", attempt, expected)
                error = caught.value
                assert isinstance(error, ConcurrencyError)
                assert (error.stream_id, error.end_event, error.position) == ("mission-m1", "MissionCompleted", 2)
                assert "'mission-m1' ended with MissionCompleted at position 2" in str(error)
                assert f"{attempt[0].event_type} refused, nothing appended" in str(error)
        assert store.last_position() == 2
        store.append("mission-m2", [ping(3)], NO_STREAM)  # other streams carry on

    def test_a_stream_ends_with_the_append_that_carries_its_end_event(self, store):
        """The append that ends a stream may still carry that tick's own record after the end event
        (the runner records the tick after its decisions); nothing may follow that append."""
        store.append("mission-m1", [MissionCompleted("m1"), ping(1)], NO_STREAM)
        with pytest.raises(StreamEnded, match="ended with MissionCompleted at position 1"):
            store.append("mission-m1", [ping(2)], 2)
        assert [r.event_type for r in store.read_stream("mission-m1")] == ["MissionCompleted", "ContractPinged"]

    def test_an_append_cannot_end_a_stream_twice(self, store):
        with pytest.raises(StreamEnded, match="ended with MissionCompleted earlier in the same append"):
            store.append("mission-m1", [MissionCompleted("m1"), ping(1), MissionAborted("m1", "twice")], NO_STREAM)
        with pytest.raises(StreamEnded, match="MissionAborted refused"):
            store.append_batch(
                [
                    ("robot-r1", NO_STREAM, [ping(1)]),
                    ("mission-m1", 0, [MissionCompleted("m1"), MissionAborted("m1", "x")]),
                ]
            )
        assert store.last_position() == 0

    def test_append_batch_to_an_ended_stream_writes_no_stream(self, store):
        store.append("mission-m1", [MissionAborted("m1", "operator")], NO_STREAM)
        with pytest.raises(StreamEnded, match="'mission-m1' ended with MissionAborted"):
            store.append_batch([("robot-r1", NO_STREAM, [ping(1)]), ("mission-m1", ANY_VERSION, [ping(2)])])
        assert store.last_position() == 1 and store.read_stream("robot-r1") == []
        # a batch that ends several streams at once closes each of them
        store.append_batch(
            [("mission-a", NO_STREAM, [MissionCompleted("a")]), ("mission-b", NO_STREAM, [MissionAborted("b", "r")])]
        )
        for stream in ("mission-a", "mission-b"):
            with pytest.raises(StreamEnded):
                store.append(stream, [ping(9)], ANY_VERSION)


class SqlStoreContract(StoreContract):
    """What the SQL backends do beyond the common contract: JSON text, decoding rows, live readers."""

    def test_envelope_records_json_payload_and_wall_clock(self, store):
        store.append("mission-m1", [ping(1)], NO_STREAM)
        (first,) = store.read_all()
        assert first.payload == {"robot": "idmind", "count": 1, "tags": ["a", "b"]}
        assert first.recorded_at > 0

    def test_unserialisable_payload_fails_before_anything_is_written(self, store):
        store.append("mission-a", [ping(1)], NO_STREAM)
        bad = ContractNoted(text="x", extra={"when": object()})
        with pytest.raises(EventEncodingError, match="field 'extra'"):
            store.append("mission-a", [ping(2), bad], 1)
        with pytest.raises(EventEncodingError, match="field 'extra'"):
            store.append("mission-a", [ContractNoted(text="x", extra={"v": math.nan})], 1)
        with pytest.raises(EventEncodingError, match="field 'extra'"):
            store.append_batch([("mission-b", NO_STREAM, [ping(3)]), ("mission-a", 1, [bad])])
        assert store.last_position() == 1

    def test_unknown_event_type_on_read_names_the_position(self, store):
        store.append("mission-a", [ping(1)], NO_STREAM)
        insert_raw(store, event_type="NoSuchEvent", payload="{}")
        with pytest.raises(EventDecodingError, match="position 2") as caught:
            store.read_all()
        assert "NoSuchEvent" in str(caught.value)
        # Undecoded reads still work, so the log can be inspected and repaired.
        assert store.read_all(decode=False)[-1].event_type == "NoSuchEvent"

    def test_newer_schema_version_on_read_names_the_position(self, store):
        insert_raw(store, event_type="ContractPinged", schema_version=9, payload='{"robot":"r"}')
        with pytest.raises(EventDecodingError, match=r"position 1: .*schema version 9"):
            store.read_stream("raw")

    def test_payload_not_fitting_the_class_names_the_position(self, store):
        insert_raw(store, event_type="ContractNoted", payload='{"wrong": 1}')
        with pytest.raises(EventDecodingError, match="position 1"):
            store.read_all()

    def test_v1_payload_is_upcast_to_v2_on_read(self, store):
        insert_raw(store, event_type="ContractPinged", schema_version=1, payload='{"name":"idmind:3"}')
        (recorded,) = store.read_all()
        assert recorded.event == ContractPinged(robot="idmind", count=3)
        assert recorded.schema_version == 1  # the stored row is never rewritten

    def test_subscribe_catches_up_then_delivers_live(self, store):
        store.append("mission-a", [ping(i) for i in range(3)], NO_STREAM)
        stop = threading.Event()
        seen: list[int] = []

        def writer() -> None:
            for i in range(3, 8):
                store.append("mission-a", [ping(i)], ANY_VERSION)

        for recorded in store.subscribe(1, stop=stop, idle_timeout=0.2):
            seen.append(recorded.event.count)
            if len(seen) == 3:
                threading.Thread(target=writer).start()
            if len(seen) == 8:
                stop.set()
        assert seen == list(range(8))

    def test_subscribe_from_below_the_first_position_starts_at_it(self, store):
        store.append("mission-a", [ping(i) for i in range(3)], NO_STREAM)
        stop = threading.Event()
        seen: list[int] = []
        give_up = threading.Timer(10.0, stop.set)  # a read that never reaches position 1 spins on empty pages
        give_up.start()
        try:
            for recorded in store.subscribe(0, batch_size=1, stop=stop, idle_timeout=0.05):
                seen.append(recorded.position)
                if len(seen) == 3:
                    stop.set()
        finally:
            give_up.cancel()
        assert seen == [1, 2, 3]

    def test_payload_text_is_json(self, store):
        store.append("mission-a", [ContractNoted("é ✓", {"k": [1, "two"]})], NO_STREAM)
        (raw,) = store.read_all(decode=False)
        assert raw.event is None
        assert json.loads(json.dumps(raw.payload)) == {"text": "é ✓", "extra": {"k": [1, "two"]}}
