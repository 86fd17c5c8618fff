"""platform keys: the bootstrap admin is set apart from the admins of a tenant

`api_keys.platform` is true for the keys that manage every tenant's keys (PLANNER_ADMIN_API_KEY,
`python -m app keys create --role admin`, `seed-demo --print-key`); an admin key without it
manages only its own tenant's keys. Existing admin keys named as the bootstrap key or the seed
key become platform keys; any other admin key (one minted through POST /v1/keys, or by the
command line without either name) becomes a tenant admin: safe by default, and the key from
PLANNER_ADMIN_API_KEY is made a platform key again at every startup.

Revision ID: 0005
Revises: 0004
Create Date: 2026-12-15
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0005"
down_revision = "0004"
branch_labels = None
depends_on = None

BOOTSTRAP_KEY_NAMES = ("PLANNER_ADMIN_API_KEY", "seed-demo")


def upgrade() -> None:
    with op.batch_alter_table("api_keys", schema=None) as batch_op:
        batch_op.add_column(
            sa.Column("platform", sa.Boolean(), nullable=False, server_default=sa.false())
        )
    keys = sa.table(
        "api_keys", sa.column("platform", sa.Boolean), sa.column("role"), sa.column("name")
    )
    op.execute(
        keys.update()
        .where(keys.c.role == "admin", keys.c.name.in_(BOOTSTRAP_KEY_NAMES))
        .values(platform=True)
    )
    with op.batch_alter_table("api_keys", schema=None) as batch_op:
        batch_op.alter_column("platform", server_default=None)


def downgrade() -> None:
    with op.batch_alter_table("api_keys", schema=None) as batch_op:
        batch_op.drop_column("platform")
