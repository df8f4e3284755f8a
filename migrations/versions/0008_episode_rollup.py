"""episode rollups: per-run sums over blocks of consecutive episodes, for fast chart series

Revision ID: 0008_episode_rollup
Revises: 0007_stage_lease
Create Date: 2026-12-13 16:30:00
"""

import sqlalchemy as sa
from alembic import op


revision = '0008_episode_rollup'
down_revision = '0007_stage_lease'
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table('episode_rollup',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('run_id', sa.Integer(), nullable=False),
    sa.Column('block', sa.Integer(), nullable=False),
    sa.Column('count', sa.Integer(), nullable=False),
    sa.Column('success', sa.Integer(), nullable=False),
    sa.Column('collision', sa.Integer(), nullable=False),
    sa.Column('timeout', sa.Integer(), nullable=False),
    sa.Column('ret_sum', sa.Float(), nullable=False),
    sa.Column('stage_max', sa.Integer(), nullable=False),
    sa.Column('sums', sa.JSON(), nullable=False),
    sa.ForeignKeyConstraint(['run_id'], ['run.id'], ),
    sa.PrimaryKeyConstraint('id'),
    sa.UniqueConstraint('run_id', 'block')
    )
    op.create_index(op.f('ix_episode_rollup_run_id'), 'episode_rollup', ['run_id'], unique=False)
    # Runs trained before this migration are rolled up on first view (reports.series rebuilds them).


def downgrade() -> None:
    op.drop_index(op.f('ix_episode_rollup_run_id'), table_name='episode_rollup')
    op.drop_table('episode_rollup')
