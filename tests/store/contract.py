"""The event-store contract, written once; each backend's test module subclasses it with `make_store`."""

from __future__ import annotations

import json
import math
import threading
from dataclasses import dataclass, field
from typing import Any

import pytest
import sqlalchemy as sa

from orchestrator.errors import ConcurrencyError, EventDecodingError, EventEncodingError
from orchestrator.events import Event, ObservationRecorded, WorkerHeartbeat, register, upcaster
from orchestrator.store import ANY_VERSION, NO_STREAM, EventStore, NewEvent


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
    """Behaviour every EventStore backend must have."""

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
        assert first.payload == {"robot": "idmind", "count": 1, "tags": ["a", "b"]}
        assert first.event == ping(1)  # tuples come back as tuples
        assert first.recorded_at > 0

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

    def test_unserialisable_payload_fails_before_anything_is_written(self, store):
        store.append("mission-a", [ping(1)], NO_STREAM)
        bad = ContractNoted(text="x", extra={"when": object()})
        with pytest.raises(EventEncodingError, match="field 'extra'"):
            store.append("mission-a", [ping(2), bad], 1)
        with pytest.raises(EventEncodingError, match="field 'extra'"):
            store.append("mission-a", [ContractNoted(text="x", extra={"v": math.nan})], 1)
        with pytest.raises(EventEncodingError, match="not an Event"):
            store.append("mission-a", [{"robot": "r"}], 1)  # type: ignore[list-item]
        assert store.last_position() == 1

    def test_empty_append_writes_nothing(self, store):
        assert store.append("mission-a", [], NO_STREAM) == []
        assert store.last_position() == 0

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

    def test_payload_text_is_json(self, store):
        store.append("mission-a", [ContractNoted("é ✓", {"k": [1, "two"]})], NO_STREAM)
        (raw,) = store.read_all(decode=False)
        assert raw.event is None
        assert json.loads(json.dumps(raw.payload)) == {"text": "é ✓", "extra": {"k": [1, "two"]}}
