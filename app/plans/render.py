"""A core `DeliveryPlan` as the API's summary, unserved list and route FeatureCollection."""

from __future__ import annotations

from typing import Any

from app.cities.projection import LocalProjection
from app.common.geojson import ALTITUDE_REFERENCE, bbox_of
from app.paths.geometry import line_string, point
from core.routing.types import DeliveryPlan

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
    collection = {
        "type": "FeatureCollection",
        "altitude_reference": ALTITUDE_REFERENCE,
        "features": features,
    }
    return with_ids_and_bbox(collection)


def with_ids_and_bbox(route: dict[str, Any]) -> dict[str, Any]:
    """The route with an `id` on every feature (`trip0-leg1`, `trip0-stop2`: the same stop
    can appear in several trips, so its own id is not unique) and its `bbox` (RFC 7946
    sections 3.2 and 5). Idempotent, so plans stored before routes carried them are completed
    when read."""
    features = []
    for feature in route["features"]:
        properties = feature["properties"]
        if properties["kind"] == "leg":
            feature_id = f"trip{properties['trip']}-leg{properties['leg']}"
        else:
            feature_id = f"trip{properties['trip']}-stop{properties['stop']}"
        features.append({"type": "Feature", "id": feature_id, **feature})
    finished = {key: value for key, value in route.items() if key != "features"}
    bbox = bbox_of([feature["geometry"] for feature in features])
    if bbox is not None:
        finished["bbox"] = bbox
    finished["features"] = features
    return finished
