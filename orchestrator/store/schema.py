"""The tables of the event store as SQLAlchemy Core metadata.

This is the shape the Alembic revisions in `migrations/` create; a test checks
the two agree. Nothing creates tables from this metadata directly.
"""

from __future__ import annotations

import sqlalchemy as sa
from sqlalchemy.dialects.postgresql import JSONB


class _JsonbText(JSONB):
    """JSONB that binds JSON text as is and hands back whatever the driver returns."""

    def bind_processor(self, dialect):
        return None

    def result_processor(self, dialect, coltype):
        return None


class JsonText(sa.types.TypeDecorator):
    """JSON held as text we serialise ourselves: TEXT on SQLite, JSONB on PostgreSQL.

    The store binds JSON *text* (already validated by `encode_event`) and reads text
    back, so payloads are serialised and parsed exactly once on either dialect.
    """

    impl = sa.Text
    cache_ok = True

    def load_dialect_impl(self, dialect: sa.Dialect) -> sa.types.TypeEngine:
        if dialect.name == "postgresql":
            return _JsonbText()
        return dialect.type_descriptor(sa.Text())

    def bind_expression(self, bindvalue):
        # Bind as plain text and let the server parse it: CAST(:p::TEXT AS JSONB) on
        # PostgreSQL, CAST(? AS TEXT) on SQLite. Binding as JSONB would make the
        # driver encode our JSON text a second time, as a JSON string.
        return sa.cast(sa.type_coerce(bindvalue, sa.Text()), self)

    def process_bind_param(self, value, dialect):
        return value

    def process_result_value(self, value, dialect):
        return value


metadata = sa.MetaData()

events = sa.Table(
    "events",
    metadata,
    sa.Column("position", sa.BigInteger().with_variant(sa.Integer(), "sqlite"), primary_key=True, autoincrement=False),
    sa.Column("stream_id", sa.String(200), nullable=False),
    sa.Column("stream_version", sa.Integer(), nullable=False),
    sa.Column("event_type", sa.String(100), nullable=False),
    sa.Column("schema_version", sa.Integer(), nullable=False),
    sa.Column("payload", JsonText(), nullable=False),
    sa.Column("metadata", JsonText(), nullable=False),
    sa.Column("command_id", sa.String(200), nullable=True),
    sa.Column("sim_time", sa.Float(), nullable=True),
    sa.Column("recorded_at", sa.Float(), nullable=False),
    sa.UniqueConstraint("stream_id", "stream_version", name="uq_events_stream_version"),
    sa.Index("ix_events_command_id", "command_id"),
    sa.Index("ix_events_event_type", "event_type"),
)

#: Leases: who holds a named role (a mission, the projector) until when, and the fencing
#: epoch that grows on every acquisition (`orchestrator.store.leases`).
leases = sa.Table(
    "leases",
    metadata,
    sa.Column("name", sa.String(200), primary_key=True),
    sa.Column("holder", sa.String(200), nullable=True),
    sa.Column("epoch", sa.BigInteger(), nullable=False),
    sa.Column("expires_at", sa.Float(), nullable=False),
    sa.Column("address", sa.String(500), nullable=True),
)

#: Live state: the newest value of a named piece of state that is not history (the world's sim
#: time and every robot's pose, a few times a second), overwritten in place (`orchestrator.store.live`).
live_state = sa.Table(
    "live_state",
    metadata,
    sa.Column("name", sa.String(200), primary_key=True),
    sa.Column("epoch", sa.BigInteger(), nullable=False),
    sa.Column("sim_time", sa.Float(), nullable=False),
    sa.Column("payload", sa.Text(), nullable=False),
    sa.Column("updated_at", sa.Float(), nullable=False),
)

#: Checkpoints: derived state (a worker's index of the log) folded up to `position`, so a reader
#: folds only what came after; never history, deletable at any time (`orchestrator.store.checkpoints`).
checkpoints = sa.Table(
    "checkpoints",
    metadata,
    sa.Column("name", sa.String(200), primary_key=True),
    sa.Column("position", sa.BigInteger(), primary_key=True),
    sa.Column("payload", sa.LargeBinary(), nullable=False),
    sa.Column("written_at", sa.Float(), nullable=False),
)

#: Streams that have ended: the position and type of the event that ended each (`Event.ends_stream`).
#: The append transaction reads it to refuse anything after a stream's end and writes it when an
#: append carries an end event (`orchestrator.store.sql`).
stream_ends = sa.Table(
    "stream_ends",
    metadata,
    sa.Column("stream_id", sa.String(200), primary_key=True),
    sa.Column("position", sa.BigInteger(), nullable=False),
    sa.Column("event_type", sa.String(100), nullable=False),
)
