"""Vehicle profile bodies. Defaults and bounds are the core's (`Vehicle`, `VEHICLE_BOUNDS`), so
an absurd value (a 0.001 degree climb, a 10-tonne "drone") is refused here with the field
named, and OpenAPI shows every field's minimum and maximum."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, StrictBool

from app.common.pagination import PageMeta
from app.common.ranges import bounded
from app.common.text import SafeName
from app.vehicles.examples import VEHICLE_CREATE, VEHICLE_OUT
from core import VEHICLE_BOUNDS, Vehicle

_D = Vehicle()


def _field(name: str, description: str) -> Any:
    return bounded(VEHICLE_BOUNDS[name], getattr(_D, name), description)


class VehicleProfile(BaseModel):
    """The drone's profile. Every field has the core's default and documented range."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    empty_mass_kg: float = _field("empty_mass_kg", "Airframe without battery (kg).")
    battery_mass_kg: float = _field("battery_mass_kg", "Battery (kg).")
    max_payload_kg: float = _field("max_payload_kg", "Largest payload it can carry (kg).")
    battery_wh: float = _field("battery_wh", "Usable battery energy (Wh).")
    cruise_speed_mps: float = _field("cruise_speed_mps", "Cruise airspeed (m/s).")
    lift_to_drag: float = _field("lift_to_drag", "Effective lift-to-drag ratio.")
    efficiency: float = _field("efficiency", "End-to-end propulsion efficiency.")
    min_turn_radius_m: float = _field("min_turn_radius_m", "Smallest horizontal turn radius (m).")
    min_vertical_radius_m: float = _field(
        "min_vertical_radius_m", "Smallest pull-up/push-over radius (m)."
    )
    max_climb_deg: float = _field("max_climb_deg", "Steepest climb (degrees).")
    max_descent_deg: float = _field("max_descent_deg", "Steepest descent (degrees).")
    descent_recovery: float = _field(
        "descent_recovery", "Share of potential energy recovered descending."
    )
    vertical_takeoff: StrictBool = Field(
        default=_D.vertical_takeoff, description="Takes off and lands vertically."
    )

    def to_core(self) -> Vehicle:
        return Vehicle(**self.model_dump(include=set(VehicleProfile.model_fields)))


class VehicleCreate(VehicleProfile):
    model_config = ConfigDict(json_schema_extra={"examples": [VEHICLE_CREATE]})

    name: SafeName | None = Field(default=None, max_length=200)


class VehicleOut(VehicleCreate):
    model_config = ConfigDict(extra="ignore", json_schema_extra={"examples": [VEHICLE_OUT]})

    id: str
    created_at: datetime


class VehiclePage(PageMeta):
    model_config = ConfigDict(
        json_schema_extra={"examples": [{"items": [VEHICLE_OUT], "next_cursor": None}]}
    )

    items: list[VehicleOut]
