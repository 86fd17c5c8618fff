"""fleet dispatch: how charging stations charge (power or swap time) and how many pads they
have; the fleet part of a plan's answer

Revision ID: 0009
Revises: 0008
Create Date: 2026-12-15
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0009"
down_revision = "0008"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("charging_stations", schema=None) as batch_op:
        batch_op.add_column(sa.Column("charge_power_w", sa.Float(), nullable=True))
        batch_op.add_column(sa.Column("swap_s", sa.Float(), nullable=True))
        batch_op.add_column(sa.Column("pads", sa.Integer(), nullable=False, server_default="1"))
    with op.batch_alter_table("plans", schema=None) as batch_op:
        batch_op.add_column(sa.Column("dispatch_json", sa.Text(), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("plans", schema=None) as batch_op:
        batch_op.drop_column("dispatch_json")
    with op.batch_alter_table("charging_stations", schema=None) as batch_op:
        batch_op.drop_column("pads")
        batch_op.drop_column("swap_s")
        batch_op.drop_column("charge_power_w")
