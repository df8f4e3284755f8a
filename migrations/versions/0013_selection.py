"""selection: a proposal's rehearsal cells; a run's rule for its final policy (the best of its last checkpoints
on validation seeds); each checkpoint's validation; an evaluation's budget and how its checkpoint was chosen

Revision ID: 0013_selection
Revises: 0012_steering
Create Date: 2026-12-18 20:00:00
"""

import sqlalchemy as sa
from alembic import op

revision = "0013_selection"
down_revision = "0012_steering"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("proposal") as batch:
        batch.add_column(sa.Column("rehearsal", sa.JSON(), nullable=False, server_default="{}"))
    with op.batch_alter_table("run") as batch:
        batch.add_column(sa.Column("selection", sa.JSON(), nullable=False, server_default="{}"))
    with op.batch_alter_table("checkpoint") as batch:
        batch.add_column(sa.Column("validation", sa.JSON(), nullable=True))
    with op.batch_alter_table("evaluation") as batch:
        batch.add_column(sa.Column("budget", sa.Integer(), nullable=True))
        batch.add_column(sa.Column("selection", sa.JSON(), nullable=False, server_default="{}"))


def downgrade() -> None:
    with op.batch_alter_table("evaluation") as batch:
        batch.drop_column("selection")
        batch.drop_column("budget")
    with op.batch_alter_table("checkpoint") as batch:
        batch.drop_column("validation")
    with op.batch_alter_table("run") as batch:
        batch.drop_column("selection")
    with op.batch_alter_table("proposal") as batch:
        batch.drop_column("rehearsal")
