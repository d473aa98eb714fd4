"""Alembic environment: runs revisions on the connection handed in by orchestrator.store.migrate."""

from __future__ import annotations

from alembic import context
from sqlalchemy import create_engine

from orchestrator.store.schema import metadata

config = context.config
connection = config.attributes.get("connection")


def _run(conn) -> None:
    context.configure(
        connection=conn,
        target_metadata=metadata,
        render_as_batch=conn.dialect.name == "sqlite",
        transaction_per_migration=True,
    )
    with context.begin_transaction():
        context.run_migrations()


if connection is not None:
    _run(connection)
else:
    url = config.get_main_option("sqlalchemy.url")
    if not url:
        raise RuntimeError("run migrations through `amrorch db upgrade`, or set sqlalchemy.url")
    with create_engine(url).connect() as conn:
        _run(conn)
        conn.commit()
