"""checkpoints: derived state folded from the log up to a position, kept so a reader need not fold from 0.

Revision ID: 0005_checkpoints
Revises: 0004_live_state
Create Date: 2026-12-24

Nothing in it is history: a row can be deleted at any time, and whoever reads it
folds the log from the start instead (`orchestrator.store.checkpoints`).
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0005_checkpoints"
down_revision = "0004_live_state"
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table(
        "checkpoints",
        sa.Column("name", sa.String(200), primary_key=True),
        sa.Column("position", sa.BigInteger(), primary_key=True),
        sa.Column("payload", sa.LargeBinary(), nullable=False),
        sa.Column("written_at", sa.Float(), nullable=False),
    )


def downgrade() -> None:
    op.drop_table("checkpoints")
