"""Each lease keeps the answers of the pages its participant has finished, so a reload, Back and
Forward or a return continues where they were.

Revision ID: 0003
Revises: 0002
"""

import sqlalchemy as sa
from alembic import op

revision = "0003"
down_revision = "0002"
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table(
        "progress",
        sa.Column("lease", sa.Integer, sa.ForeignKey("leases.number"), primary_key=True, autoincrement=False),
        sa.Column("page", sa.Integer, nullable=False),
        sa.Column("answers", sa.Text, nullable=False),
        sa.Column("saved", sa.Float, nullable=False),
    )


def downgrade() -> None:
    op.drop_table("progress")
