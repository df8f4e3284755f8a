"""review controls: run pause/stop requests, proposed code and diff on decisions

Revision ID: 0002_review_controls
Revises: 0001
Create Date: 2026-12-13 16:10:00
"""

import sqlalchemy as sa
import sqlmodel
from alembic import op


revision = '0002_review_controls'
down_revision = '0001'
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table('run') as batch:
        batch.add_column(sa.Column('control', sqlmodel.sql.sqltypes.AutoString(length=10), nullable=False, server_default=''))
    with op.batch_alter_table('decision') as batch:
        batch.add_column(sa.Column('proposed_code', sa.Text(), nullable=False, server_default=''))
        batch.add_column(sa.Column('diff', sa.Text(), nullable=False, server_default=''))


def downgrade() -> None:
    with op.batch_alter_table('decision') as batch:
        batch.drop_column('diff')
        batch.drop_column('proposed_code')
    with op.batch_alter_table('run') as batch:
        batch.drop_column('control')
