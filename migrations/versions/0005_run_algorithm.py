"""run.algorithm: the learner of a run (ppo / a2c / dqn / sac); run.method names its preset

Revision ID: 0005_run_algorithm
Revises: 0004_reward_candidates
Create Date: 2026-12-13 16:20:00
"""

import sqlalchemy as sa
from alembic import op

revision = "0005_run_algorithm"
down_revision = "0004_reward_candidates"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("run") as batch:
        batch.add_column(sa.Column("algorithm", sa.String(length=10), nullable=False, server_default="ppo"))


def downgrade() -> None:
    with op.batch_alter_table("run") as batch:
        batch.drop_column("algorithm")
