"""Schema migrations through Alembic; the revisions live in `migrations/` (shipped with the wheel).

The schema exists only through these revisions. On PostgreSQL an advisory lock
makes concurrent upgrades (several workers starting at once) take turns.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import sqlalchemy as sa
from alembic import command
from alembic.config import Config
from alembic.runtime.migration import MigrationContext
from alembic.script import ScriptDirectory

from orchestrator.log import get_logger
from orchestrator.resources import data_path

_log = get_logger("store.migrate")

_MIGRATION_LOCK_KEY = 0x616D6D6967  # "ammig"


def alembic_config(connection: sa.Connection | None = None) -> Config:
    """An Alembic Config pointing at the shipped revisions, optionally bound to a connection."""
    config = Config()
    config.set_main_option("script_location", str(data_path("migrations")))
    if connection is not None:
        config.attributes["connection"] = connection
    return config


@contextlib.contextmanager
def _migration_connection(engine: sa.Engine) -> Iterator[sa.Connection]:
    with engine.connect() as conn:
        if engine.dialect.name == "postgresql":
            conn.execute(sa.text("SELECT pg_advisory_lock(:k)"), {"k": _MIGRATION_LOCK_KEY})
            conn.commit()
        try:
            yield conn
        finally:
            if engine.dialect.name == "postgresql":
                conn.rollback()
                conn.execute(sa.text("SELECT pg_advisory_unlock(:k)"), {"k": _MIGRATION_LOCK_KEY})
                conn.commit()


def upgrade_schema(engine: sa.Engine, revision: str = "head") -> None:
    """Apply revisions up to `revision` (no-op when already there)."""
    if revision == "head" and current_revision(engine) == head_revision():
        return
    with _migration_connection(engine) as conn:
        before = MigrationContext.configure(conn).get_current_revision()
        command.upgrade(alembic_config(conn), revision)
        conn.commit()
        after = MigrationContext.configure(conn).get_current_revision()
    if before != after:
        _log.info("schema.upgraded", url=_display(engine), before=before, after=after)


def downgrade_schema(engine: sa.Engine, revision: str) -> None:
    """Revert revisions down to `revision` ("base" removes every table)."""
    with _migration_connection(engine) as conn:
        command.downgrade(alembic_config(conn), revision)
        conn.commit()
    _log.info("schema.downgraded", url=_display(engine), to=revision)


def _display(engine: sa.Engine) -> str:
    return engine.url.render_as_string(hide_password=True)


def current_revision(engine: sa.Engine) -> str | None:
    """The revision the database is at, or None for an empty database."""
    with engine.connect() as conn:
        return MigrationContext.configure(conn).get_current_revision()


def head_revision() -> str:
    """The newest revision shipped with this code."""
    head = ScriptDirectory.from_config(alembic_config()).get_current_head()
    assert head is not None
    return head
