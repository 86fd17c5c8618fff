"""The charging stations table. Only lon/lat are stored; local metres are derived from the
city's projection when planning, so a station upload does not need the city's centre."""

from __future__ import annotations

from sqlalchemy import Float, ForeignKey, Integer, String, UniqueConstraint
from sqlalchemy.orm import Mapped, mapped_column

from app.db.base import ID_LENGTH, Base


class ChargingStationRecord(Base):
    __tablename__ = "charging_stations"
    __table_args__ = (UniqueConstraint("city_id", "station_id"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    city_id: Mapped[str] = mapped_column(
        String(ID_LENGTH), ForeignKey("cities.id", ondelete="CASCADE"), index=True
    )
    station_id: Mapped[str] = mapped_column(String(200))
    name: Mapped[str | None] = mapped_column(String(200))
    lon: Mapped[float] = mapped_column(Float)
    lat: Mapped[float] = mapped_column(Float)
    charge_power_w: Mapped[float | None] = mapped_column(Float)
    """Charging power (W): a full battery after the energy used / this. None with `swap_s`,
    or when the upload gave neither (plans then charge at PLANNER_STATION_CHARGE_POWER_W)."""
    swap_s: Mapped[float | None] = mapped_column(Float)
    """A battery swap: a full battery after this many seconds, whatever was used."""
    pads: Mapped[int] = mapped_column(Integer, default=1, server_default="1")
    """Drones that can charge at once."""
