"""A lease records when and why its participant left without answers (declined consent, or
failed the sound check), so the slot goes back to the study and they are not given another.

Revision ID: 0004
Revises: 0003
"""

import sqlalchemy as sa
from alembic import op

revision = "0004"
down_revision = "0003"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("leases") as batch:
        batch.add_column(sa.Column("left", sa.Float, nullable=True))
        batch.add_column(sa.Column("left_reason", sa.String(32), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("leases") as batch:
        batch.drop_column("left_reason")
        batch.drop_column("left")
