"""Plan request and response bodies."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, HttpUrl, UrlConstraints, field_validator

from app.common.geojson import ALTITUDE_REFERENCE, Feature, GroundPosition
from app.paths.schemas import LegOptions, VehicleChoice
from core.routing.engine import DEFAULT_METHOD, METHODS

PlanStatus = Literal["complete", "partial", "infeasible"]


class Delivery(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    id: str = Field(min_length=1, max_length=200)
    location: GroundPosition
    payload_kg: float = Field(ge=0, le=1000, description="Parcel mass (kg).")


class PlanOptions(LegOptions):
    method: str = Field(
        default=DEFAULT_METHOD,
        description="Sequencing method of the core.",
        json_schema_extra={"enum": list(METHODS)},
    )
    reserve_wh: float = Field(
        default=0.0, ge=0, le=1_000_000, description="Battery energy kept back on every trip (Wh)."
    )
    seed: int = Field(default=0, ge=0, le=2**31 - 1, description="Seed of every random choice.")
    use_charging_stations: bool = Field(default=True, description="Plan with the city's stations.")

    @field_validator("method")
    @classmethod
    def _known_method(cls, method: str) -> str:
        if method not in METHODS:
            raise ValueError(f"method must be one of {', '.join(METHODS)}")
        return method


class PlanRequest(VehicleChoice):
    depot: GroundPosition
    deliveries: list[Delivery] = Field(
        min_length=1, description="At most PLANNER_MAX_DELIVERIES_PER_PLAN (200 by default)."
    )
    options: PlanOptions = PlanOptions()
    callback_url: Annotated[HttpUrl, UrlConstraints(max_length=2048)] | None = Field(
        default=None,
        # Left out of dumps when unset: fingerprints and stored requests stay as they were.
        exclude_if=lambda url: url is None,
        description="Makes the request asynchronous (202 and a job, see /v1/jobs): the job's "
        "final state is POSTed here once, signed with the tenant's callback secret (see the "
        "`planJobFinished` callback). Only public addresses unless the operator allows others "
        "(PLANNER_CALLBACK_ALLOWED_NETWORKS / _HOSTS); 422 `callback_url_not_allowed`.",
    )


class PlanSummary(BaseModel):
    total_energy_wh: float
    total_distance_m: float
    total_duration_s: float
    trips: int
    charging_stops: int
    served: int
    unserved: int


class UnservedDelivery(BaseModel):
    id: str
    reason: str = Field(description="payload_too_heavy, unreachable, in_safety_zone, no_leg.")
    message: str


class RouteCollection(BaseModel):
    """A LineString per leg (properties: kind "leg", trip, leg, from_id, to_id, length_m,
    energy_wh, duration_s, payload_kg) and a Point per stop (properties: kind depot, customer
    or charging_station, id, trip, arrival_s, energy_since_charge_wh, payload_on_board_kg).
    Heights are metres above the ground."""

    type: Literal["FeatureCollection"] = "FeatureCollection"
    altitude_reference: Literal["AGL"] = ALTITUDE_REFERENCE
    features: list[Feature]


class PlanOut(BaseModel):
    id: str
    status: PlanStatus = Field(
        description="complete: all served; partial: some unserved; infeasible: none served."
    )
    city_id: str
    city_version: int = Field(description="Building version the plan was made in.")
    vehicle_id: str | None
    created_at: datetime
    summary: PlanSummary
    unserved: list[UnservedDelivery]
    route: RouteCollection
