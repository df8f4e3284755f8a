"""run schedule: reward revision interval (N_R) and the eps-greedy curriculum schedule per run

Revision ID: 0010_run_schedule
Revises: 0009_replay
Create Date: 2026-12-13 19:20:00
"""

import sqlalchemy as sa
from alembic import op


revision = '0010_run_schedule'
down_revision = '0009_replay'
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table('run') as batch:
        batch.add_column(sa.Column('reward_interval', sa.Integer(), nullable=False, server_default='1000'))
        batch.add_column(sa.Column('eps_schedule', sa.JSON(), nullable=False, server_default='{}'))
    # Runs made before this revision revised the reward every stage: keep that for them.
    op.execute('UPDATE run SET reward_interval = stage_episodes')


def downgrade() -> None:
    with op.batch_alter_table('run') as batch:
        batch.drop_column('eps_schedule')
        batch.drop_column('reward_interval')
