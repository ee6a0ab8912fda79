"""imports keep the original's command gaps: how often the player acted

Revision ID: 0010
Revises: 0009
Create Date: 2026-12-23 23:10:00

`imports.command_gaps` holds, for one imported log, how many of the player's consecutive body
commands were how many cycles apart (`understudy.cases.pace`, as JSON `{"2": 90, "1": 10}`): a
case base's pace is the lower quartile of its imports' gaps pooled, which an imitator keeps
live. NULL for every log imported before this revision (it adds nothing to the pace).
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0010"
down_revision: str | None = "0009"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("imports") as batch:
        batch.add_column(sa.Column("command_gaps", sa.JSON(), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("imports") as batch:
        batch.drop_column("command_gaps")
