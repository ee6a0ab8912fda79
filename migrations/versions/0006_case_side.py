"""cases keep the viewer's side, so scenes are named relative to it

Revision ID: 0006
Revises: 0005
Create Date: 2026-12-18 19:30:00

Rows stored before this revision did not keep the side. A see alone cannot tell it (the field is
symmetric about its centre), but the sees before kick-off can: every player starts in its own
half, which is x < 0 for the left side. So each import's side is read off where its sees at
cycle 0 place the player; an import with no such see (a log begun after kick-off), or whose
sees disagree, keeps no side and its scenes keep the server's names, as before. Every case base
whose rows gained a side gets a new version, so indexes and adaptation rules are rebuilt.
"""

from __future__ import annotations

from collections import Counter, defaultdict
from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0006"
down_revision: str | None = "0005"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

_AGREEMENT = 0.9  # the share of an import's kick-off sees that must place it in one half


def upgrade() -> None:
    with op.batch_alter_table("cases") as batch:
        batch.add_column(sa.Column("side", sa.String(length=1), nullable=True))
    conn = op.get_bind()
    sides = _sides_at_kick_off(conn)
    if not sides:
        return
    cases = sa.table("cases", sa.column("import_id"), sa.column("side"), sa.column("case_base_id"))
    for import_id, side in sides.items():
        conn.execute(cases.update().where(cases.c.import_id == import_id).values(side=side))
    touched = list(
        conn.execute(
            sa.select(cases.c.case_base_id).where(cases.c.import_id.in_(list(sides))).distinct()
        ).scalars()
    )
    bases = sa.table("case_bases", sa.column("id"), sa.column("version"))
    conn.execute(
        bases.update().where(bases.c.id.in_(list(touched))).values(version=bases.c.version + 1)
    )


def _sides_at_kick_off(conn: sa.Connection) -> dict[int, str]:
    # imported here: the core's parser and self-localisation are what the imports used
    from understudy.play.agents.base import locate
    from understudy.protocol import ProtocolError, parse_see

    cases = sa.table("cases", sa.column("import_id"), sa.column("see"))
    votes: dict[int, Counter[str]] = defaultdict(Counter)
    rows = conn.execute(
        sa.select(cases.c.import_id, cases.c.see).where(cases.c.see.like("(see 0 %"))
    )
    for import_id, see in rows:
        try:
            where = locate(parse_see(see))
        except ProtocolError:
            continue
        if where is not None and where[0] != 0.0:
            votes[import_id]["l" if where[0] < 0 else "r"] += 1
    out: dict[int, str] = {}
    for import_id, count in votes.items():
        side, n = count.most_common(1)[0]
        if n >= _AGREEMENT * sum(count.values()):
            out[import_id] = side
    return out


def downgrade() -> None:
    with op.batch_alter_table("cases") as batch:
        batch.drop_column("side")
