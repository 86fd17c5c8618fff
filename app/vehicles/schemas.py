"""Vehicle profile bodies. Defaults and bounds mirror the core's `Vehicle`; the upper bounds
refuse absurd values (a 10-tonne "drone") before they reach the planner."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field, StrictBool

from app.common.pagination import PageMeta
from app.vehicles.examples import VEHICLE_CREATE, VEHICLE_OUT
from core import Vehicle

_D = Vehicle()

Mass = Annotated[float, Field(gt=0, le=1000)]
Angle = Annotated[float, Field(gt=0, lt=90)]
Radius = Annotated[float, Field(gt=0, le=10_000)]


class VehicleProfile(BaseModel):
    """The drone's profile. Every field has the core's default."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    empty_mass_kg: Mass = Field(
        default=_D.empty_mass_kg, description="Airframe without battery (kg)."
    )
    battery_mass_kg: Mass = Field(default=_D.battery_mass_kg, description="Battery (kg).")
    max_payload_kg: float = Field(
        default=_D.max_payload_kg, ge=0, le=1000, description="Largest payload it can carry (kg)."
    )
    battery_wh: float = Field(
        default=_D.battery_wh, gt=0, le=1_000_000, description="Usable battery energy (Wh)."
    )
    cruise_speed_mps: float = Field(
        default=_D.cruise_speed_mps, gt=0, le=100, description="Cruise airspeed (m/s)."
    )
    lift_to_drag: float = Field(
        default=_D.lift_to_drag, gt=0, le=50, description="Effective lift-to-drag ratio."
    )
    efficiency: float = Field(
        default=_D.efficiency, gt=0, le=1, description="End-to-end propulsion efficiency, (0, 1]."
    )
    min_turn_radius_m: Radius = Field(
        default=_D.min_turn_radius_m, description="Smallest horizontal turn radius (m)."
    )
    min_vertical_radius_m: Radius = Field(
        default=_D.min_vertical_radius_m, description="Smallest pull-up/push-over radius (m)."
    )
    max_climb_deg: Angle = Field(default=_D.max_climb_deg, description="Steepest climb (degrees).")
    max_descent_deg: Angle = Field(
        default=_D.max_descent_deg, description="Steepest descent (degrees)."
    )
    descent_recovery: float = Field(
        default=_D.descent_recovery,
        ge=0,
        le=1,
        description="Share of potential energy recovered descending, [0, 1].",
    )
    vertical_takeoff: StrictBool = Field(
        default=_D.vertical_takeoff, description="Takes off and lands vertically."
    )

    def to_core(self) -> Vehicle:
        return Vehicle(**self.model_dump(include=set(VehicleProfile.model_fields)))


class VehicleCreate(VehicleProfile):
    model_config = ConfigDict(json_schema_extra={"examples": [VEHICLE_CREATE]})

    name: str | None = Field(default=None, max_length=200)


class VehicleOut(VehicleCreate):
    model_config = ConfigDict(extra="ignore", json_schema_extra={"examples": [VEHICLE_OUT]})

    id: str
    created_at: datetime


class VehiclePage(PageMeta):
    model_config = ConfigDict(
        json_schema_extra={"examples": [{"items": [VEHICLE_OUT], "next_cursor": None}]}
    )

    items: list[VehicleOut]
