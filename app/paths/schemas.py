"""Path request and response bodies; the request parts shared with plans live here too."""

from __future__ import annotations

from typing import Any, Literal, Self

from pydantic import BaseModel, ConfigDict, Field, model_validator

from app.common.geojson import ALTITUDE_REFERENCE, Geometry, Position
from app.common.ranges import bounded
from app.vehicles.schemas import VehicleProfile
from core.model import PLANNING_BOUNDS, VEHICLE_BOUNDS, PlanningParams

_P = PlanningParams()


class LegOptions(BaseModel):
    """How a leg is flown. Altitudes are metres above the ground."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    cruise_altitude_m: float = bounded(
        PLANNING_BOUNDS["cruise_altitude_m"],
        _P.cruise_altitude_m,
        "Preferred cruise height (m AGL).",
    )
    max_altitude_m: float = bounded(
        PLANNING_BOUNDS["max_altitude_m"],
        _P.max_altitude_m,
        "Ceiling (m AGL); at least cruise_altitude_m.",
    )
    safety_distance_m: float = bounded(
        PLANNING_BOUNDS["safety_distance_m"],
        _P.safety_distance_m,
        "Clearance kept from every building (m); one of PLANNER_SAFETY_DISTANCES_M.",
    )


class VehicleChoice(BaseModel):
    """Exactly one of `vehicle_id` (a stored vehicle) or `vehicle` (an inline profile)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    city_id: str = Field(max_length=64)
    vehicle_id: str | None = Field(default=None, max_length=64)
    vehicle: VehicleProfile | None = None

    @model_validator(mode="after")
    def _one_vehicle(self) -> Self:
        if (self.vehicle_id is None) == (self.vehicle is None):
            raise ValueError("give exactly one of `vehicle_id` or `vehicle`")
        return self


class PathRequest(VehicleChoice):
    start: Position
    goal: Position
    payload_kg: float = Field(
        default=0.0,
        ge=0,
        le=VEHICLE_BOUNDS["max_payload_kg"].maximum,
        description="Payload on board (kg); at most the vehicle's max_payload_kg.",
    )
    options: LegOptions = LegOptions()


class DecisionOut(BaseModel):
    action: str
    building_id: str | None
    reason: str


class PathProperties(BaseModel):
    city_id: str
    city_version: int = Field(description="Building version the path was planned in.")
    length_m: float
    energy_wh: float
    duration_s: float
    payload_kg: float
    decisions: list[DecisionOut] = Field(description="Buildings flown around or over, and why.")


class PathFeature(BaseModel):
    """A GeoJSON Feature: a LineString of [lon, lat, height] positions (height m AGL) no more
    than 2 m apart, from start to goal, take-off and landing included."""

    type: Literal["Feature"] = "Feature"
    altitude_reference: Literal["AGL"] = ALTITUDE_REFERENCE
    geometry: Geometry
    properties: PathProperties


def leg_params(options: LegOptions, time_budget_s: float) -> dict[str, Any]:
    """Keyword arguments of the core's `PlanningParams` for these options."""
    return {
        "cruise_altitude_m": options.cruise_altitude_m,
        "max_altitude_m": options.max_altitude_m,
        "safety_distance_m": options.safety_distance_m,
        "time_budget_s": time_budget_s,
    }
