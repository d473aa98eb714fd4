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
