"""What paths and plans share: loading a city version and a vehicle for planning, positions to
local metres, and the mapping of the core's failures to stable error codes.

The database session is closed before the planner runs, so a long plan never holds a pooled
connection; the loaded city version is immutable, so planning needs nothing else from the
database.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sqlalchemy.orm import Session

from app.cities.buildings import BuildingService
from app.cities.cache import CityModel
from app.cities.service import CityService
from app.errors import ErrorItem, OutsideCity, PayloadTooHeavy
from app.paths.schemas import VehicleChoice
from app.resources import Resources
from app.vehicles.service import VehicleService
from core.model import FailureReason, Vehicle

FAILURE_CODES = {
    FailureReason.START_IN_SAFETY_ZONE: "start_in_safety_zone",
    FailureReason.GOAL_IN_SAFETY_ZONE: "goal_in_safety_zone",
    FailureReason.BLOCKED: "no_path",
    FailureReason.ABOVE_MAX_ALTITUDE: "above_max_altitude",
    FailureReason.BUDGET_EXHAUSTED: "planning_timeout",
}


@dataclass(frozen=True)
class PlanningContext:
    model: CityModel
    vehicle: Vehicle
    vehicle_id: str | None


def load_context(session: Session, resources: Resources, choice: VehicleChoice) -> PlanningContext:
    city = CityService(session, resources).require(choice.city_id)
    vehicle = VehicleService(session).resolve(choice.vehicle_id, choice.vehicle)
    model = BuildingService(session, resources).city_model(city)
    session.close()
    return PlanningContext(model=model, vehicle=vehicle, vehicle_id=choice.vehicle_id)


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
