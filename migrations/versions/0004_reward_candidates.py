"""reward candidates: K per run, short-evaluation budget, candidates with their ranking on proposals

Revision ID: 0004_reward_candidates
Revises: 0003_accounts
Create Date: 2026-12-13 16:40:00
"""

import sqlalchemy as sa
from alembic import op

revision = "0004_reward_candidates"
down_revision = "0003_accounts"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("run") as batch:
        batch.add_column(sa.Column("reward_candidates", sa.Integer(), nullable=False, server_default="1"))
        batch.add_column(sa.Column("rank_episodes", sa.Integer(), nullable=False, server_default="4"))
    with op.batch_alter_table("proposal") as batch:
        batch.add_column(sa.Column("candidates", sa.JSON(), nullable=False, server_default="[]"))


def downgrade() -> None:
    with op.batch_alter_table("proposal") as batch:
        batch.drop_column("candidates")
    with op.batch_alter_table("run") as batch:
        batch.drop_column("rank_episodes")
        batch.drop_column("reward_candidates")
