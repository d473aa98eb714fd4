"""The live_state table: the newest value of a named piece of live state (the world's clock and poses).

Revision ID: 0004_live_state
Revises: 0003_stream_ends
Create Date: 2026-12-16
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0004_live_state"
down_revision = "0003_stream_ends"
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table(
        "live_state",
        sa.Column("name", sa.String(200), primary_key=True),
        sa.Column("epoch", sa.BigInteger(), nullable=False),
        sa.Column("sim_time", sa.Float(), nullable=False),
        sa.Column("payload", sa.Text(), nullable=False),
        sa.Column("updated_at", sa.Float(), nullable=False),
    )


def downgrade() -> None:
    op.drop_table("live_state")
