"""A core `DeliveryPlan` as the API's summary, unserved list and route FeatureCollection."""

from __future__ import annotations

from typing import Any

from app.cities.projection import LocalProjection
from app.common.geojson import ALTITUDE_REFERENCE
from app.paths.geometry import line_string, point
from core import DeliveryPlan

STOP_KINDS = {"depot": "depot", "customer": "customer", "station": "charging_station"}


def status_of(plan: DeliveryPlan, deliveries: int) -> str:
    if not plan.unserved:
        return "complete"
    return "infeasible" if len(plan.unserved) == deliveries else "partial"


def summary(plan: DeliveryPlan, deliveries: int) -> dict[str, Any]:
    return {
        "total_energy_wh": plan.total_energy_wh,
        "total_distance_m": plan.total_distance_m,
        "total_duration_s": plan.total_duration_s,
        "trips": len(plan.trips),
        "charging_stops": plan.charging_stops,
        "served": deliveries - len(plan.unserved),
        "unserved": len(plan.unserved),
    }


def unserved(plan: DeliveryPlan) -> list[dict[str, Any]]:
    return [{"id": u.customer_id, "reason": u.reason, "message": u.message} for u in plan.unserved]


def route(plan: DeliveryPlan, projection: LocalProjection) -> dict[str, Any]:
    features: list[dict[str, Any]] = []
    for trip_index, trip in enumerate(plan.trips):
        for leg_index, leg in enumerate(trip.legs):
            origin, target = trip.stops[leg_index], trip.stops[leg_index + 1]
            features.append(
                {
                    "type": "Feature",
                    "geometry": line_string(leg.samples, projection),
                    "properties": {
                        "kind": "leg",
                        "trip": trip_index,
                        "leg": leg_index,
                        "from_id": origin.id,
                        "to_id": target.id,
                        "length_m": leg.length_m,
                        "energy_wh": leg.energy_wh,
                        "duration_s": leg.duration_s,
                        "payload_kg": origin.payload_on_board_kg,
                    },
                }
            )
        for stop_index, stop in enumerate(trip.stops):
            features.append(
                {
                    "type": "Feature",
                    "geometry": point(stop.x_m, stop.y_m, projection),
                    "properties": {
                        "kind": STOP_KINDS[stop.kind],
                        "id": stop.id,
                        "trip": trip_index,
                        "stop": stop_index,
                        "arrival_s": stop.arrival_s,
                        "energy_since_charge_wh": stop.energy_since_charge_wh,
                        "payload_on_board_kg": stop.payload_on_board_kg,
                    },
                }
            )
    return {
        "type": "FeatureCollection",
        "altitude_reference": ALTITUDE_REFERENCE,
        "features": features,
    }
