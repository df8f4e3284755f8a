"""experiments: a grid of runs with one budget; each run may belong to one

Revision ID: 0011_experiment
Revises: 0010_run_schedule
Create Date: 2026-12-15 10:30:00
"""

import sqlalchemy as sa
import sqlmodel
from alembic import op


revision = '0011_experiment'
down_revision = '0010_run_schedule'
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table('experiment',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('name', sqlmodel.sql.sqltypes.AutoString(length=200), nullable=False),
    sa.Column('created_by', sqlmodel.sql.sqltypes.AutoString(length=100), nullable=False),
    sa.Column('spec', sa.JSON(), nullable=False),
    sa.Column('created_at', sa.DateTime(), nullable=False),
    sa.PrimaryKeyConstraint('id')
    )
    with op.batch_alter_table('run') as batch:
        batch.add_column(sa.Column('experiment_id', sa.Integer(), nullable=True))
        batch.create_index('ix_run_experiment_id', ['experiment_id'], unique=False)
        batch.create_foreign_key('fk_run_experiment_id', 'experiment', ['experiment_id'], ['id'])


def downgrade() -> None:
    with op.batch_alter_table('run') as batch:
        batch.drop_constraint('fk_run_experiment_id', type_='foreignkey')
        batch.drop_index('ix_run_experiment_id')
        batch.drop_column('experiment_id')
    op.drop_table('experiment')
