"""stream_ends: one row per stream that has ended, so the store refuses anything after its end.

Revision ID: 0003_stream_ends
Revises: 0002_leases
Create Date: 2026-12-16

Filled from the log on upgrade: a stream ends at its first event of a type that ends streams
(`Event.ends_stream`), as the registry knows them now.
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0003_stream_ends"
down_revision = "0002_leases"
branch_labels = None
depends_on = None


def upgrade() -> None:
    from orchestrator.events import end_event_types

    op.create_table(
        "stream_ends",
        sa.Column("stream_id", sa.String(200), primary_key=True),
        sa.Column("position", sa.BigInteger(), nullable=False),
        sa.Column("event_type", sa.String(100), nullable=False),
    )
    ends = sorted(end_event_types())
    if ends:
        names = ", ".join(f":t{i}" for i in range(len(ends)))
        op.get_bind().execute(
            sa.text(
                "INSERT INTO stream_ends (stream_id, position, event_type) "
                "SELECT e.stream_id, e.position, e.event_type FROM events e "
                f"WHERE e.event_type IN ({names}) AND e.position = ("
                f"SELECT min(f.position) FROM events f WHERE f.stream_id = e.stream_id AND f.event_type IN ({names}))"
            ),
            {f"t{i}": name for i, name in enumerate(ends)},
        )


def downgrade() -> None:
    op.drop_table("stream_ends")
