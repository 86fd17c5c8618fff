"""restriction airspace: a city's uploaded set (versioned) and temporary volumes; plans that
replace others

Revision ID: 0007
Revises: 0006
Create Date: 2026-12-21
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0007"
down_revision = "0006"
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table(
        "restriction_sets",
        sa.Column("city_id", sa.String(length=32), nullable=False),
        sa.Column("version", sa.Integer(), nullable=False),
        sa.Column("count", sa.Integer(), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.ForeignKeyConstraint(
            ["city_id"],
            ["cities.id"],
            name=op.f("fk_restriction_sets_city_id_cities"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("city_id", name=op.f("pk_restriction_sets")),
    )
    op.create_table(
        "restrictions",
        sa.Column("id", sa.Integer(), autoincrement=True, nullable=False),
        sa.Column("city_id", sa.String(length=32), nullable=False),
        sa.Column("restriction_id", sa.String(length=200), nullable=False),
        sa.Column("set_version", sa.Integer(), nullable=True),
        sa.Column("feature_index", sa.Integer(), nullable=False),
        sa.Column("kind", sa.String(length=16), nullable=False),
        sa.Column("name", sa.String(length=200), nullable=True),
        sa.Column("reason", sa.String(length=500), nullable=True),
        sa.Column("floor_m", sa.Float(), nullable=False),
        sa.Column("ceiling_m", sa.Float(), nullable=True),
        sa.Column("max_altitude_m", sa.Float(), nullable=True),
        sa.Column("radius_m", sa.Float(), nullable=True),
        sa.Column("valid_from", sa.DateTime(timezone=True), nullable=True),
        sa.Column("valid_until", sa.DateTime(timezone=True), nullable=True),
        sa.Column("geometry_json", sa.Text(), nullable=False),
        sa.Column("footprint_wkb", sa.LargeBinary(), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.ForeignKeyConstraint(
            ["city_id"],
            ["cities.id"],
            name=op.f("fk_restrictions_city_id_cities"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_restrictions")),
        sa.UniqueConstraint("city_id", "restriction_id", name=op.f("uq_restrictions_city_id")),
    )
    with op.batch_alter_table("restrictions", schema=None) as batch_op:
        batch_op.create_index("ix_restrictions_city_id", ["city_id"], unique=False)
    op.create_table(
        "plan_replacements",
        sa.Column("plan_id", sa.String(length=32), nullable=False),
        sa.Column("replaces_plan_id", sa.String(length=32), nullable=False),
        sa.Column("reported_position_json", sa.Text(), nullable=False),
        sa.Column("reported_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("changes_json", sa.Text(), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.ForeignKeyConstraint(
            ["plan_id"],
            ["plans.id"],
            name=op.f("fk_plan_replacements_plan_id_plans"),
            ondelete="CASCADE",
        ),
        sa.ForeignKeyConstraint(
            ["replaces_plan_id"],
            ["plans.id"],
            name=op.f("fk_plan_replacements_replaces_plan_id_plans"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("plan_id", name=op.f("pk_plan_replacements")),
    )
    with op.batch_alter_table("plan_replacements", schema=None) as batch_op:
        batch_op.create_index(
            "ix_plan_replacements_replaces_plan_id", ["replaces_plan_id"], unique=False
        )


def downgrade() -> None:
    with op.batch_alter_table("plan_replacements", schema=None) as batch_op:
        batch_op.drop_index("ix_plan_replacements_replaces_plan_id")
    op.drop_table("plan_replacements")
    with op.batch_alter_table("restrictions", schema=None) as batch_op:
        batch_op.drop_index("ix_restrictions_city_id")
    op.drop_table("restrictions")
    op.drop_table("restriction_sets")
