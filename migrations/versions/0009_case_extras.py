"""cases keep their extras: what the player sent beside the body command in one answer

Revision ID: 0009
Revises: 0008
Create Date: 2026-12-23 15:10:00

`cases.extras` holds the commands of a case's answer other than its body command
(`understudy.cases.case.Case.extras` under the answer pairing: turn_neck, change_view,
attentionto, say, pointto) as a JSON list of command texts; NULL where there are none, as for
every row stored before this revision and every case of the other pairings.
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0009"
down_revision: str | None = "0008"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("cases") as batch:
        batch.add_column(sa.Column("extras", sa.JSON(), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("cases") as batch:
        batch.drop_column("extras")
