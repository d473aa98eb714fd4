"""Alembic revisions: upgrade -> downgrade -> upgrade on both dialects; metadata matches the schema."""

from __future__ import annotations

import sqlalchemy as sa
from alembic.autogenerate import compare_metadata
from alembic.runtime.migration import MigrationContext

from orchestrator.store import NO_STREAM, open_store
from orchestrator.store.migrate import (
    current_revision,
    downgrade_schema,
    head_revision,
    upgrade_schema,
)
from orchestrator.store.schema import metadata
from tests.store.contract import ping


def _tables(engine: sa.Engine) -> set[str]:
    return set(sa.inspect(engine).get_table_names())


def _round_trip(url: str) -> None:
    store = open_store(url, upgrade=False)
    engine = store.engine
    try:
        assert current_revision(engine) is None
        assert "events" not in _tables(engine)
        upgrade_schema(engine)
        assert current_revision(engine) == head_revision()
        store.append("mission-a", [ping(1)], NO_STREAM)
        downgrade_schema(engine, "base")
        assert current_revision(engine) is None
        assert "events" not in _tables(engine)
        upgrade_schema(engine)
        assert current_revision(engine) == head_revision()
        assert store.last_position() == 0
        with engine.connect() as conn:
            diff = compare_metadata(MigrationContext.configure(conn), metadata)
        assert diff == [], f"Core metadata and migrated schema differ: {diff}"
    finally:
        store.close()


def test_migrations_round_trip_on_sqlite(sqlite_url):
    _round_trip(sqlite_url)


def test_migrations_round_trip_on_postgres(pg_url):
    _round_trip(pg_url)


def test_open_store_upgrades_a_fresh_database_once(sqlite_url):
    with open_store(sqlite_url) as store:
        assert current_revision(store.engine) == head_revision()
    with open_store(sqlite_url) as store:  # second open: already at head, nothing to do
        assert current_revision(store.engine) == head_revision()


def test_upgrading_a_log_marks_the_streams_that_ended_there(any_url):
    """0003 fills stream_ends from the log: the first end event of a stream ends it, even in a log
    that (written before the store enforced it) carries a second one."""
    import pytest

    from orchestrator.errors import StreamEnded
    from orchestrator.events import MissionAborted, MissionCompleted, encode_event
    from tests.store.contract import insert_raw

    store = open_store(any_url, upgrade=False)
    try:
        upgrade_schema(store.engine, "0002_leases")
        rows = [
            ("mission-m1", ping(1)),
            ("mission-m1", MissionCompleted("m1")),
            ("mission-m1", MissionAborted("m1", "after the end")),
            ("mission-m2", ping(2)),
        ]
        versions: dict[str, int] = {}
        for stream, event in rows:
            versions[stream] = versions.get(stream, 0) + 1
            event_type, schema_version, payload = encode_event(event)
            insert_raw(
                store,
                stream_id=stream,
                stream_version=versions[stream],
                event_type=event_type,
                schema_version=schema_version,
                payload=payload,
            )
        upgrade_schema(store.engine)
        with pytest.raises(StreamEnded, match="'mission-m1' ended with MissionCompleted at position 2"):
            store.append("mission-m1", [ping(3)], -1)
        assert store.append("mission-m2", [ping(4)], 1) == [5]
    finally:
        store.close()
