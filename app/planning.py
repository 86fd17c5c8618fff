"""What paths and plans share: loading a city version and a vehicle for planning, positions to
local metres, and the mapping of the core's failures to stable error codes.

The database session is closed before the planner runs, so a long plan never holds a pooled
connection; the loaded city version is immutable, so planning needs nothing else from the
database.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

from sqlalchemy.orm import Session

from app.cities.buildings import BuildingService
from app.cities.cache import CityModel
from app.cities.service import CityService
from app.errors import (
    ErrorItem,
    OutsideCity,
    PayloadTooHeavy,
    PlannerBusy,
    PlanningTimeout,
    UnsupportedSafetyDistance,
)
from app.paths.schemas import VehicleChoice
from app.resources import Resources
from app.settings import Settings
from app.vehicles.service import VehicleService
from core import FailureReason, Vehicle

FAILURE_CODES = {
    FailureReason.START_IN_SAFETY_ZONE: "start_in_safety_zone",
    FailureReason.GOAL_IN_SAFETY_ZONE: "goal_in_safety_zone",
    FailureReason.BLOCKED: "no_path",
    FailureReason.NO_ROOM_TO_CLIMB_OUT: "no_room_to_climb_out",
    FailureReason.NO_ROOM_TO_GLIDE_IN: "no_room_to_glide_in",
    FailureReason.ABOVE_MAX_ALTITUDE: "above_max_altitude",
    FailureReason.BUDGET_EXHAUSTED: "planning_timeout",
}


@dataclass(frozen=True)
class PlanningContext:
    model: CityModel
    vehicle: Vehicle
    vehicle_id: str | None


def load_context(
    session: Session, resources: Resources, choice: VehicleChoice, tenant_id: str
) -> PlanningContext:
    city = CityService(session, resources, tenant_id).require(choice.city_id)
    vehicle = VehicleService(session, tenant_id).resolve(choice.vehicle_id, choice.vehicle)
    model = BuildingService(session, resources, tenant_id).city_model(city)
    session.close()
    return PlanningContext(model=model, vehicle=vehicle, vehicle_id=choice.vehicle_id)


def check_safety_distance(safety_distance_m: float, settings: Settings) -> None:
    """Only the configured safety distances: each one used keeps an envelope layer per city
    version in memory, so an open-ended choice would let a client grow memory and make
    requests build layers at will."""
    if not any(
        math.isclose(safety_distance_m, d, abs_tol=1e-9) for d in settings.safety_distances_m
    ):
        allowed = ", ".join(f"{d:g}" for d in settings.safety_distances_m)
        raise UnsupportedSafetyDistance(
            f"safety_distance_m {safety_distance_m:g} is not one of {allowed} "
            "(PLANNER_SAFETY_DISTANCES_M)",
            [
                ErrorItem(
                    field="options.safety_distance_m",
                    reason="unsupported_safety_distance",
                    message=f"one of {allowed}",
                )
            ],
        )


PLANNER_BUSY_RETRY_AFTER_S = 2


@contextmanager
def planning_slot(resources: Resources) -> Iterator[None]:
    """Hold one of PLANNER_PLANNING_CONCURRENCY slots while planning. Admission control: a
    CPU-bound planner sharing the cores with twenty others gets a twentieth of the wall-clock
    budget it was promised; queued here instead, its budget starts when it gets a slot."""
    if not resources.planning_slots.acquire(timeout=resources.settings.planning_queue_wait_s):
        raise PlannerBusy(
            "every planning slot stayed busy; retry shortly",
            headers={"Retry-After": str(PLANNER_BUSY_RETRY_AFTER_S)},
        )
    try:
        yield
    finally:
        resources.planning_slots.release()


def prepare_layer(model: CityModel, safety_distance_m: float, deadline: float) -> float:
    """Build (or find) the envelope layer of `safety_distance_m` and return the planning
    budget left before `deadline` (time.monotonic()). A layer other than the default one is
    built here on first use, so its cost counts against the request's budget; when nothing is
    left the request is `planning_timeout`, never a partial answer."""
    model.index.layer(safety_distance_m)
    remaining = deadline - time.monotonic()
    if remaining <= 0.05:
        raise PlanningTimeout("the time budget ran out while building the city's envelopes")
    return remaining


def check_payload(payload_kg: float, vehicle: Vehicle, item_id: str | None = None) -> None:
    if payload_kg > vehicle.max_payload_kg:
        raise PayloadTooHeavy(
            f"payload {payload_kg:g} kg exceeds the vehicle's {vehicle.max_payload_kg:g} kg",
            [
                ErrorItem(
                    id=item_id,
                    reason="payload_exceeds_capacity",
                    message="payload above max_payload_kg",
                )
            ]
            if item_id
            else None,
        )


def local_point(
    model: CityModel, position: list[float], max_radius_m: float, what: str
) -> tuple[float, float, float]:
    """(x, y, z) in the city's local metres; z is the height above ground (0 when omitted)."""
    x, y = model.projection.point_to_local(position[0], position[1])
    if math.hypot(x, y) > max_radius_m:
        raise OutsideCity(
            f"the {what} is more than {max_radius_m:g} m from the city centre",
            [ErrorItem(field=what, reason="outside_city", message="too far from the city centre")],
        )
    return x, y, position[2] if len(position) == 3 else 0.0
