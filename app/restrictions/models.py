"""Tables of the restrictions domain: a city's uploaded restriction set (versioned like its
buildings; only the current version's volumes are kept) and the temporary volumes posted one
at a time. Geometry is kept as uploaded (GeoJSON text, WGS84) and as the footprint the planner
loads (WKB in the city's local metres, a circle as the polygon circumscribing it)."""

from __future__ import annotations

from datetime import datetime

from sqlalchemy import Float, ForeignKey, Integer, LargeBinary, String, Text, UniqueConstraint
from sqlalchemy.orm import Mapped, mapped_column

from app.db.base import ID_LENGTH, Base, CreatedAtMixin, UTCDateTime


class RestrictionSet(CreatedAtMixin, Base):
    """The version counter of a city's uploaded set: one row per city."""

    __tablename__ = "restriction_sets"

    city_id: Mapped[str] = mapped_column(
        String(ID_LENGTH), ForeignKey("cities.id", ondelete="CASCADE"), primary_key=True
    )
    version: Mapped[int] = mapped_column(Integer, default=0)
    count: Mapped[int] = mapped_column(Integer, default=0)


class RestrictionRecord(CreatedAtMixin, Base):
    __tablename__ = "restrictions"
    __table_args__ = (UniqueConstraint("city_id", "restriction_id"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    city_id: Mapped[str] = mapped_column(
        String(ID_LENGTH), ForeignKey("cities.id", ondelete="CASCADE"), index=True
    )
    restriction_id: Mapped[str] = mapped_column(String(200))
    set_version: Mapped[int | None] = mapped_column(Integer)
    """The uploaded set's version it belongs to; None: a temporary volume (POST)."""
    feature_index: Mapped[int] = mapped_column(Integer, default=0)
    kind: Mapped[str] = mapped_column(String(16))
    name: Mapped[str | None] = mapped_column(String(200))
    reason: Mapped[str | None] = mapped_column(String(500))
    floor_m: Mapped[float] = mapped_column(Float)
    ceiling_m: Mapped[float | None] = mapped_column(Float)
    """None: unlimited."""
    max_altitude_m: Mapped[float | None] = mapped_column(Float)
    radius_m: Mapped[float | None] = mapped_column(Float)
    valid_from: Mapped[datetime | None] = mapped_column(UTCDateTime())
    valid_until: Mapped[datetime | None] = mapped_column(UTCDateTime())
    geometry_json: Mapped[str] = mapped_column(Text)
    footprint_wkb: Mapped[bytes] = mapped_column(LargeBinary)


class PlanReplacement(CreatedAtMixin, Base):
    """A plan made by re-planning another in flight: what it replaces, what the vehicle
    reported and what changed."""

    __tablename__ = "plan_replacements"

    plan_id: Mapped[str] = mapped_column(
        String(ID_LENGTH), ForeignKey("plans.id", ondelete="CASCADE"), primary_key=True
    )
    replaces_plan_id: Mapped[str] = mapped_column(
        String(ID_LENGTH), ForeignKey("plans.id", ondelete="CASCADE"), index=True
    )
    reported_position_json: Mapped[str] = mapped_column(Text)
    reported_at: Mapped[datetime] = mapped_column(UTCDateTime())
    changes_json: Mapped[str] = mapped_column(Text)
