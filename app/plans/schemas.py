"""Plan request and response bodies."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Literal

from pydantic import (
    AwareDatetime,
    BaseModel,
    ConfigDict,
    Field,
    HttpUrl,
    UrlConstraints,
    field_validator,
)

from app.common.geojson import (
    ALTITUDE_REFERENCE,
    BBOX_DESCRIPTION,
    GroundPosition,
    LineString,
    Point,
)
from app.common.text import SafeName
from app.paths.schemas import DEPARTURE_TIME, AvoidedRestriction, PathOptions, VehicleChoice
from app.plans.examples import PLAN_OUT, PLAN_REQUEST, ROUTE
from core import DEFAULT_METHOD, METHODS, VEHICLE_BOUNDS

PlanStatus = Literal["complete", "partial", "infeasible"]
StopKind = Literal["depot", "customer", "charging_station"]
"""The API's names of the core's stop kinds (`app.plans.render.STOP_KINDS`)."""
UnservedReason = Literal[
    "payload_too_heavy", "unreachable", "in_safety_zone", "no_leg", "in_restricted_airspace"
]
"""The core's reasons (`core.routing.solution.UnservedReason`), and a re-plan's
`in_restricted_airspace` (a delivery inside a no-fly volume active from the re-plan on)."""


class Delivery(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    id: SafeName = Field(min_length=1, max_length=200)
    location: GroundPosition
    payload_kg: float = Field(
        ge=0,
        le=VEHICLE_BOUNDS["max_payload_kg"].maximum,
        description="Parcel mass (kg), taken to 1 g.",
    )


class PlanOptions(PathOptions):
    method: str = Field(
        default=DEFAULT_METHOD,
        description="Sequencing method of the core.",
        json_schema_extra={"enum": list(METHODS)},
    )
    reserve_wh: float = Field(
        default=0.0,
        ge=0,
        le=VEHICLE_BOUNDS["battery_wh"].maximum,
        description="Battery energy kept back on every trip (Wh).",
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
    model_config = ConfigDict(json_schema_extra={"examples": [PLAN_REQUEST]})

    depot: GroundPosition
    deliveries: list[Delivery] = Field(
        min_length=1, description="At most PLANNER_MAX_DELIVERIES_PER_PLAN (200 by default)."
    )
    departure_time: AwareDatetime | None = DEPARTURE_TIME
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
    restrictions_avoided: list[AvoidedRestriction] = Field(
        default=[], description="Restrictions the straight way of some leg crosses, kept out of."
    )


class UnservedDelivery(BaseModel):
    id: str
    reason: UnservedReason = Field(
        description="payload_too_heavy: heavier than the vehicle carries; unreachable: beyond "
        "the battery, even via stations; in_safety_zone: inside a building's safety zone; "
        "no_leg: no safe leg to or from it; in_restricted_airspace (re-plans): inside a no-fly "
        "volume active from the re-plan on."
    )
    message: str


class LegProperties(BaseModel):
    kind: Literal["leg"] = "leg"
    trip: int = Field(description="Trip index, from 0; a trip starts and ends at the depot.")
    leg: int = Field(description="Leg index within the trip, from 0.")
    from_id: str = Field(description="Id of the stop the leg leaves.")
    to_id: str = Field(description="Id of the stop the leg reaches.")
    length_m: float
    energy_wh: float
    duration_s: float
    payload_kg: float = Field(description="Load on board while the leg is flown.")


class LegFeature(BaseModel):
    type: Literal["Feature"] = "Feature"
    id: str = Field(description="`trip{trip}-leg{leg}`, unique in the route.")
    geometry: LineString
    properties: LegProperties


class StopProperties(BaseModel):
    kind: StopKind
    id: str = Field(description="The depot's, delivery's or charging station's id.")
    trip: int
    stop: int = Field(description="Stop index within the trip, from 0 (the depot).")
    arrival_s: float = Field(description="Time since the trip's take-off.")
    energy_since_charge_wh: float = Field(
        description="Energy used since the last charge (the depot or a station)."
    )
    payload_on_board_kg: float


class StopFeature(BaseModel):
    type: Literal["Feature"] = "Feature"
    id: str = Field(description="`trip{trip}-stop{stop}`, unique in the route.")
    geometry: Point
    properties: StopProperties


class ExcludedStation(BaseModel):
    """A charging station the plan did not use."""

    id: str
    reason: str = Field(
        description="outside_city, outside_coverage, or in_safety_zone (closer to a building "
        "than the plan's safety_distance_m)."
    )
    message: str


class RouteCollection(BaseModel):
    """A LineString per leg and a Point per stop, trip by trip. Heights are metres above the
    ground."""

    model_config = ConfigDict(json_schema_extra={"examples": [ROUTE]})

    type: Literal["FeatureCollection"] = "FeatureCollection"
    altitude_reference: Literal["AGL"] = ALTITUDE_REFERENCE
    bbox: Annotated[list[float], Field(min_length=6, max_length=6)] | None = Field(
        default=None,
        description=BBOX_DESCRIPTION + " Absent when the route is empty (nothing served).",
    )
    features: list[LegFeature | StopFeature]


class PlanOut(BaseModel):
    model_config = ConfigDict(json_schema_extra={"examples": [PLAN_OUT]})

    id: str
    status: PlanStatus = Field(
        description="complete: all served; partial: some unserved; infeasible: none served."
    )
    city_id: str
    city_version: int = Field(description="Building version the plan was made in.")
    vehicle_id: str | None
    created_at: datetime
    departure_time: datetime | None = Field(
        default=None,
        description="When the plan's first trip leaves (its legs follow one after the other); "
        "null for plans made before departure times.",
    )
    summary: PlanSummary
    unserved: list[UnservedDelivery]
    excluded_stations: list[ExcludedStation] = Field(
        default_factory=list,
        description="The city's charging stations this plan left out, and why: a station "
        "inside a building's safety zone at the plan's safety distance, or outside the "
        "coverage of the day, is never used.",
    )
    route: RouteCollection
