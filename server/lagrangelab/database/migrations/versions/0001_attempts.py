"""The attempts of students, as the code created them before there were migrations.

A database made by that code (the table without ``alembic_version``) is stamped with this
revision instead of running it (``lagrangelab.database.migrate``).

Revision ID: 0001
Revises:
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0001"
down_revision = None
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table(
        "attempts",
        sa.Column("id", sa.Integer, primary_key=True, autoincrement=True),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("exercise_id", sa.String(200), nullable=False),
        sa.Column("student", sa.String(100), nullable=False),
        sa.Column("answer", sa.Text, nullable=False),
        sa.Column("format", sa.String(10), nullable=False),
        sa.Column("status", sa.String(16), nullable=False),
        sa.Column("score", sa.Float, nullable=False),
        sa.Column("diagnosis", sa.String(40), nullable=False),
        sa.Column("feedback", sa.Text, nullable=False),
    )
    op.create_index("ix_attempts_exercise_id", "attempts", ["exercise_id"])


def downgrade() -> None:
    op.drop_index("ix_attempts_exercise_id", table_name="attempts")
    op.drop_table("attempts")
