"""coverage of a city, repairs of a building version, stations a plan excluded

Revision ID: 0004
Revises: 0003
Create Date: 2026-12-20
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0004"
down_revision = "0003"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("cities", schema=None) as batch_op:
        batch_op.add_column(sa.Column("coverage_wkb", sa.LargeBinary(), nullable=True))
    with op.batch_alter_table("building_versions", schema=None) as batch_op:
        batch_op.add_column(
            sa.Column("repairs_json", sa.Text(), nullable=False, server_default="[]")
        )
    with op.batch_alter_table("plans", schema=None) as batch_op:
        batch_op.add_column(
            sa.Column("excluded_stations_json", sa.Text(), nullable=False, server_default="[]")
        )


def downgrade() -> None:
    with op.batch_alter_table("plans", schema=None) as batch_op:
        batch_op.drop_column("excluded_stations_json")
    with op.batch_alter_table("building_versions", schema=None) as batch_op:
        batch_op.drop_column("repairs_json")
    with op.batch_alter_table("cities", schema=None) as batch_op:
        batch_op.drop_column("coverage_wkb")
