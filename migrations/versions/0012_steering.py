"""steering: a reviewer's curriculum choice, eps and structured feedback on each decision

Revision ID: 0012_steering
Revises: 0011_experiment
Create Date: 2026-12-15 13:40:00
"""

import sqlalchemy as sa
import sqlmodel
from alembic import op

revision = "0012_steering"
down_revision = "0011_experiment"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("decision") as batch:
        batch.add_column(
            sa.Column("proposed_cell", sqlmodel.sql.sqltypes.AutoString(length=50), nullable=False, server_default="")
        )
        batch.add_column(
            sa.Column("final_cell", sqlmodel.sql.sqltypes.AutoString(length=50), nullable=False, server_default="")
        )
        batch.add_column(sa.Column("eps", sa.Float(), nullable=True))
        batch.add_column(sa.Column("feedback", sa.JSON(), nullable=False, server_default="{}"))
    # decisions made before: the stage trained on the proposal's cell
    op.execute(
        "UPDATE decision SET proposed_cell = (SELECT curriculum_cell FROM proposal WHERE proposal.id = decision.proposal_id)"
    )
    op.execute("UPDATE decision SET final_cell = proposed_cell WHERE action <> 'reject'")


def downgrade() -> None:
    with op.batch_alter_table("decision") as batch:
        batch.drop_column("feedback")
        batch.drop_column("eps")
        batch.drop_column("final_cell")
        batch.drop_column("proposed_cell")
