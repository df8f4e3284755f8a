"""evaluation: S/C/TO matrices of a run's checkpoints

Revision ID: 0006_evaluation
Revises: 0005_run_algorithm
Create Date: 2026-12-13 16:30:00
"""

import sqlalchemy as sa
from alembic import op

revision = "0006_evaluation"
down_revision = "0005_run_algorithm"
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table(
        "evaluation",
        sa.Column("id", sa.Integer(), primary_key=True),
        sa.Column("run_id", sa.Integer(), sa.ForeignKey("run.id"), nullable=False),
        sa.Column("checkpoint", sa.Text(), nullable=False),
        sa.Column("algorithm", sa.String(length=10), nullable=False),
        sa.Column("episodes_per_cell", sa.Integer(), nullable=False),
        sa.Column("cells", sa.JSON(), nullable=False),
        sa.Column("seconds", sa.Float(), nullable=False),
        sa.Column("created_at", sa.DateTime(), nullable=False),
    )
    op.create_index("ix_evaluation_run_id", "evaluation", ["run_id"])


def downgrade() -> None:
    op.drop_index("ix_evaluation_run_id", table_name="evaluation")
    op.drop_table("evaluation")
