"""case bases keep the adaptation learned of their cases

Revision ID: 0004
Revises: 0003
Create Date: 2026-12-18 14:25:00
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0004"
down_revision: str | None = "0003"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("case_bases") as batch:
        batch.add_column(sa.Column("adaptation", sa.JSON(), nullable=True))
        batch.add_column(sa.Column("adaptation_version", sa.Integer(), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("case_bases") as batch:
        batch.drop_column("adaptation_version")
        batch.drop_column("adaptation")
