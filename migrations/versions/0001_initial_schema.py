"""initial schema: cities, buildings, stations, vehicles, plans

Revision ID: 0001
Revises:
Create Date: 2026-12-13
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0001"
down_revision = None
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table(
        "cities",
        sa.Column("id", sa.String(length=32), nullable=False),
        sa.Column("name", sa.String(length=200), nullable=False),
        sa.Column("center_lon", sa.Float(), nullable=True),
        sa.Column("center_lat", sa.Float(), nullable=True),
        sa.Column("center_source", sa.String(length=16), nullable=True),
        sa.Column("building_version", sa.Integer(), nullable=False),
        sa.Column("building_count", sa.Integer(), nullable=False),
        sa.Column("updated_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_cities")),
    )
    op.create_table(
        "vehicles",
        sa.Column("id", sa.String(length=32), nullable=False),
        sa.Column("name", sa.String(length=200), nullable=True),
        sa.Column("empty_mass_kg", sa.Float(), nullable=False),
        sa.Column("battery_mass_kg", sa.Float(), nullable=False),
        sa.Column("max_payload_kg", sa.Float(), nullable=False),
        sa.Column("battery_wh", sa.Float(), nullable=False),
        sa.Column("cruise_speed_mps", sa.Float(), nullable=False),
        sa.Column("lift_to_drag", sa.Float(), nullable=False),
        sa.Column("efficiency", sa.Float(), nullable=False),
        sa.Column("min_turn_radius_m", sa.Float(), nullable=False),
        sa.Column("min_vertical_radius_m", sa.Float(), nullable=False),
        sa.Column("max_climb_deg", sa.Float(), nullable=False),
        sa.Column("max_descent_deg", sa.Float(), nullable=False),
        sa.Column("descent_recovery", sa.Float(), nullable=False),
        sa.Column("vertical_takeoff", sa.Boolean(), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_vehicles")),
    )
    op.create_table(
        "building_versions",
        sa.Column("id", sa.Integer(), autoincrement=True, nullable=False),
        sa.Column("city_id", sa.String(length=32), nullable=False),
        sa.Column("version", sa.Integer(), nullable=False),
        sa.Column("building_count", sa.Integer(), nullable=False),
        sa.Column("skipped_count", sa.Integer(), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.ForeignKeyConstraint(
            ["city_id"],
            ["cities.id"],
            name=op.f("fk_building_versions_city_id_cities"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_building_versions")),
        sa.UniqueConstraint("city_id", "version", name=op.f("uq_building_versions_city_id")),
    )
    with op.batch_alter_table("building_versions", schema=None) as batch_op:
        batch_op.create_index(batch_op.f("ix_building_versions_city_id"), ["city_id"], unique=False)

    op.create_table(
        "charging_stations",
        sa.Column("id", sa.Integer(), autoincrement=True, nullable=False),
        sa.Column("city_id", sa.String(length=32), nullable=False),
        sa.Column("station_id", sa.String(length=200), nullable=False),
        sa.Column("name", sa.String(length=200), nullable=True),
        sa.Column("lon", sa.Float(), nullable=False),
        sa.Column("lat", sa.Float(), nullable=False),
        sa.ForeignKeyConstraint(
            ["city_id"],
            ["cities.id"],
            name=op.f("fk_charging_stations_city_id_cities"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_charging_stations")),
        sa.UniqueConstraint("city_id", "station_id", name=op.f("uq_charging_stations_city_id")),
    )
    with op.batch_alter_table("charging_stations", schema=None) as batch_op:
        batch_op.create_index(batch_op.f("ix_charging_stations_city_id"), ["city_id"], unique=False)

    op.create_table(
        "plans",
        sa.Column("id", sa.String(length=32), nullable=False),
        sa.Column("city_id", sa.String(length=32), nullable=False),
        sa.Column("city_version", sa.Integer(), nullable=False),
        sa.Column("vehicle_id", sa.String(length=32), nullable=True),
        sa.Column("status", sa.String(length=16), nullable=False),
        sa.Column("request_json", sa.Text(), nullable=False),
        sa.Column("summary_json", sa.Text(), nullable=False),
        sa.Column("unserved_json", sa.Text(), nullable=False),
        sa.Column("route_json", sa.Text(), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.ForeignKeyConstraint(
            ["city_id"], ["cities.id"], name=op.f("fk_plans_city_id_cities"), ondelete="CASCADE"
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_plans")),
    )
    with op.batch_alter_table("plans", schema=None) as batch_op:
        batch_op.create_index(batch_op.f("ix_plans_city_id"), ["city_id"], unique=False)

    op.create_table(
        "buildings",
        sa.Column("id", sa.Integer(), autoincrement=True, nullable=False),
        sa.Column("version_id", sa.Integer(), nullable=False),
        sa.Column("feature_index", sa.Integer(), nullable=False),
        sa.Column("building_id", sa.String(length=200), nullable=False),
        sa.Column("height_m", sa.Float(), nullable=False),
        sa.Column("height_source", sa.String(length=16), nullable=False),
        sa.Column("geometry_wkb", sa.LargeBinary(), nullable=False),
        sa.Column("footprint_wkb", sa.LargeBinary(), nullable=False),
        sa.ForeignKeyConstraint(
            ["version_id"],
            ["building_versions.id"],
            name=op.f("fk_buildings_version_id_building_versions"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_buildings")),
    )
    with op.batch_alter_table("buildings", schema=None) as batch_op:
        batch_op.create_index(
            "ix_buildings_version_feature", ["version_id", "feature_index"], unique=True
        )


def downgrade() -> None:
    with op.batch_alter_table("buildings", schema=None) as batch_op:
        batch_op.drop_index("ix_buildings_version_feature")

    op.drop_table("buildings")
    with op.batch_alter_table("plans", schema=None) as batch_op:
        batch_op.drop_index(batch_op.f("ix_plans_city_id"))

    op.drop_table("plans")
    with op.batch_alter_table("charging_stations", schema=None) as batch_op:
        batch_op.drop_index(batch_op.f("ix_charging_stations_city_id"))

    op.drop_table("charging_stations")
    with op.batch_alter_table("building_versions", schema=None) as batch_op:
        batch_op.drop_index(batch_op.f("ix_building_versions_city_id"))

    op.drop_table("building_versions")
    op.drop_table("vehicles")
    op.drop_table("cities")
