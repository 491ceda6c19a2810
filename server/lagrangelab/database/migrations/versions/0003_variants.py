"""Each student's variant of an exercise: the numbers of an attempt, and the seeds.

``attempts.variant`` holds the variant's numbers as JSON (``""`` for an exercise without
``variants:``, and for every row made before this revision); ``variant_seeds`` the seeds
the instructor re-drew (one row per course with ``student = ""``, one per re-seeded
student). See :mod:`lagrangelab.exercises.attempts`.

Revision ID: 0003
Revises: 0002
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0003"
down_revision = "0002"
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.add_column("attempts", sa.Column("variant", sa.Text, nullable=False, server_default=""))
    op.create_table(
        "variant_seeds",
        sa.Column("course", sa.String(200), primary_key=True),
        sa.Column("student", sa.String(100), primary_key=True),
        sa.Column("seed", sa.String(64), nullable=False),
        sa.Column("updated_at", sa.DateTime(timezone=True), nullable=False),
    )


def downgrade() -> None:
    op.drop_table("variant_seeds")
    with op.batch_alter_table("attempts") as batch:  # SQLite drops a column by a copy
        batch.drop_column("variant")
