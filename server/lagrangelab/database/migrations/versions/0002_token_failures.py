"""Wrong instructor tokens per address, shared by every worker (lagrangelab.database.throttle).

Revision ID: 0002
Revises: 0001
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0002"
down_revision = "0001"
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table(
        "token_failures",
        sa.Column("id", sa.Integer, primary_key=True, autoincrement=True),
        sa.Column("address", sa.String(64), nullable=False),
        sa.Column("failed_at", sa.Float, nullable=False),
    )
    op.create_index(
        "ix_token_failures_address_failed_at", "token_failures", ["address", "failed_at"]
    )


def downgrade() -> None:
    op.drop_index("ix_token_failures_address_failed_at", table_name="token_failures")
    op.drop_table("token_failures")
