"""steering: a reviewer's curriculum choice, eps and structured feedback on each decision; preferences
between recorded episodes, which may be played by a reward candidate's short-evaluation policy; a password
reset by an admin that forces a change at the next login; tags, notes and archiving of runs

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
    with op.batch_alter_table("replay") as batch:
        batch.add_column(sa.Column("proposal_id", sa.Integer(), nullable=True))
        batch.add_column(sa.Column("candidate", sa.Integer(), nullable=True))
        batch.create_foreign_key("fk_replay_proposal_id", "proposal", ["proposal_id"], ["id"])
    op.create_table(
        "preference",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("run_id", sa.Integer(), nullable=False),
        sa.Column("better_id", sa.Integer(), nullable=False),
        sa.Column("worse_id", sa.Integer(), nullable=False),
        sa.Column("tags", sa.JSON(), nullable=False),
        sa.Column("comment", sa.Text(), nullable=False),
        sa.Column("actor", sqlmodel.sql.sqltypes.AutoString(length=100), nullable=False),
        sa.Column("created_at", sa.DateTime(), nullable=False),
        sa.ForeignKeyConstraint(["run_id"], ["run.id"]),
        sa.ForeignKeyConstraint(["better_id"], ["replay.id"]),
        sa.ForeignKeyConstraint(["worse_id"], ["replay.id"]),
        sa.PrimaryKeyConstraint("id"),
    )
    op.create_index("ix_preference_run_id", "preference", ["run_id"], unique=False)
    with op.batch_alter_table("app_user") as batch:
        batch.add_column(sa.Column("must_change_password", sa.Boolean(), nullable=False, server_default=sa.false()))
    with op.batch_alter_table("run") as batch:
        batch.add_column(sa.Column("tags", sa.JSON(), nullable=False, server_default="[]"))
        batch.add_column(sa.Column("notes", sa.Text(), nullable=False, server_default=""))
        batch.add_column(sa.Column("archived", sa.Boolean(), nullable=False, server_default=sa.false()))


def downgrade() -> None:
    with op.batch_alter_table("run") as batch:
        batch.drop_column("archived")
        batch.drop_column("notes")
        batch.drop_column("tags")
    with op.batch_alter_table("app_user") as batch:
        batch.drop_column("must_change_password")
    op.drop_index("ix_preference_run_id", table_name="preference")
    op.drop_table("preference")
    with op.batch_alter_table("replay") as batch:
        batch.drop_constraint("fk_replay_proposal_id", type_="foreignkey")
        batch.drop_column("candidate")
        batch.drop_column("proposal_id")
    with op.batch_alter_table("decision") as batch:
        batch.drop_column("feedback")
        batch.drop_column("eps")
        batch.drop_column("final_cell")
        batch.drop_column("proposed_cell")
