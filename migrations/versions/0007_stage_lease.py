"""stage lease: heartbeat_at and attempts, so a stage held by a lost worker is found and rerun

Revision ID: 0007_stage_lease
Revises: 0006_evaluation
Create Date: 2026-12-13 16:15:00
"""

import sqlalchemy as sa
import sqlmodel
from alembic import op


revision = "0007_stage_lease"
down_revision = "0006_evaluation"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("stage") as batch:
        batch.add_column(sa.Column("heartbeat_at", sqlmodel.sql.sqltypes.UTCDateTime(), nullable=True))
        batch.add_column(sa.Column("attempts", sa.Integer(), nullable=False, server_default="0"))


def downgrade() -> None:
    with op.batch_alter_table("stage") as batch:
        batch.drop_column("attempts")
        batch.drop_column("heartbeat_at")
