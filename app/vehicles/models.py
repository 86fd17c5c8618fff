"""The vehicles table: one column per field of the core's `Vehicle`."""

from __future__ import annotations

from sqlalchemy import Boolean, Float, ForeignKey, String
from sqlalchemy.orm import Mapped, mapped_column

from app.db.base import ID_LENGTH, Base, CreatedAtMixin, new_id


class VehicleRecord(CreatedAtMixin, Base):
    __tablename__ = "vehicles"

    id: Mapped[str] = mapped_column(String(ID_LENGTH), primary_key=True, default=new_id)
    tenant_id: Mapped[str] = mapped_column(
        String(ID_LENGTH), ForeignKey("tenants.id", ondelete="CASCADE"), index=True
    )
    name: Mapped[str | None] = mapped_column(String(200))
    empty_mass_kg: Mapped[float] = mapped_column(Float)
    battery_mass_kg: Mapped[float] = mapped_column(Float)
    max_payload_kg: Mapped[float] = mapped_column(Float)
    battery_wh: Mapped[float] = mapped_column(Float)
    cruise_speed_mps: Mapped[float] = mapped_column(Float)
    lift_to_drag: Mapped[float] = mapped_column(Float)
    efficiency: Mapped[float] = mapped_column(Float)
    min_turn_radius_m: Mapped[float] = mapped_column(Float)
    min_vertical_radius_m: Mapped[float] = mapped_column(Float)
    max_climb_deg: Mapped[float] = mapped_column(Float)
    max_descent_deg: Mapped[float] = mapped_column(Float)
    descent_recovery: Mapped[float] = mapped_column(Float)
    vertical_takeoff: Mapped[bool] = mapped_column(Boolean)
