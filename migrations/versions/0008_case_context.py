"""cases keep their context; weight sets may weigh the context features

Revision ID: 0008
Revises: 0007
Create Date: 2026-12-23 13:30:00

`cases.context` holds a case's context (`understudy.cases.context.CaseContext.to_json`) as JSON
text; rows stored before this revision have none (NULL), which the similarity reads as the empty
context. `weight_sets.features` holds the context features' weights (`weights.FEATURES` order);
NULL, as for every weight set stored before, means they all weigh 0: the weight set means what
it meant.
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0008"
down_revision: str | None = "0007"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("cases") as batch:
        batch.add_column(sa.Column("context", sa.Text(), nullable=True))
    with op.batch_alter_table("weight_sets") as batch:
        batch.add_column(sa.Column("features", sa.JSON(), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("weight_sets") as batch:
        batch.drop_column("features")
    with op.batch_alter_table("cases") as batch:
        batch.drop_column("context")
