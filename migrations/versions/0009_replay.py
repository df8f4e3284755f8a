"""replay: recorded episodes of stage checkpoints for the bird's-eye replay

Revision ID: 0009_replay
Revises: 0008_episode_rollup
Create Date: 2026-12-13 16:50:00
"""

import sqlalchemy as sa
import sqlmodel
from alembic import op


revision = '0009_replay'
down_revision = '0008_episode_rollup'
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table('replay',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('run_id', sa.Integer(), nullable=False),
    sa.Column('stage_index', sa.Integer(), nullable=False),
    sa.Column('cell', sqlmodel.sql.sqltypes.AutoString(length=50), nullable=False),
    sa.Column('seed', sa.Integer(), nullable=False),
    sa.Column('outcome', sqlmodel.sql.sqltypes.AutoString(length=10), nullable=False),
    sa.Column('frames', sa.Integer(), nullable=False),
    sa.Column('data', sa.JSON(), nullable=False),
    sa.Column('created_at', sa.DateTime(), nullable=False),
    sa.ForeignKeyConstraint(['run_id'], ['run.id'], ),
    sa.PrimaryKeyConstraint('id')
    )
    op.create_index(op.f('ix_replay_run_id'), 'replay', ['run_id'], unique=False)


def downgrade() -> None:
    op.drop_index(op.f('ix_replay_run_id'), table_name='replay')
    op.drop_table('replay')
