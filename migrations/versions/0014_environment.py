"""environment: the numeric stack (package versions, CPU) that trained each checkpoint; a run's number of
environment processes, fixed for all its stages

Revision ID: 0014_environment
Revises: 0013_selection
Create Date: 2026-12-21 08:00:00
"""

import sqlalchemy as sa
from alembic import op

revision = "0014_environment"
down_revision = "0013_selection"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("checkpoint") as batch:
        batch.add_column(sa.Column("environment", sa.JSON(), nullable=True))
    with op.batch_alter_table("run") as batch:
        batch.add_column(sa.Column("n_envs", sa.Integer(), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("run") as batch:
        batch.drop_column("n_envs")
    with op.batch_alter_table("checkpoint") as batch:
        batch.drop_column("environment")
