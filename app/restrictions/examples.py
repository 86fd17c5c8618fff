"""Examples of the restrictions domain's bodies, for the OpenAPI document (the demo city)."""

from __future__ import annotations

from typing import Any

STADIUM: dict[str, Any] = {
    "type": "Feature",
    "id": "stadium",
    "geometry": {
        "type": "Polygon",
        "coordinates": [
            [
                [24.9360, 60.1685],
                [24.9372, 60.1685],
                [24.9372, 60.1692],
                [24.9360, 60.1692],
                [24.9360, 60.1685],
            ]
        ],
    },
    "properties": {
        "kind": "no_fly",
        "name": "Stadium",
        "reason": "match day",
        "floor_m": 0,
        "ceiling_m": 150,
        "valid_from": "2026-12-20T15:00:00Z",
        "valid_until": "2026-12-20T19:00:00Z",
    },
}

HELIPAD: dict[str, Any] = {
    "type": "Feature",
    "id": "helipad",
    "geometry": {"type": "Point", "coordinates": [24.9395, 60.1702]},
    "properties": {
        "kind": "altitude_limit",
        "name": "Hospital helipad",
        "reason": "approach path",
        "radius_m": 120,
        "max_altitude_m": 30,
    },
}

RESTRICTIONS_UPLOAD: dict[str, Any] = {"type": "FeatureCollection", "features": [STADIUM, HELIPAD]}

TEMPORARY_RESTRICTION: dict[str, Any] = {
    "type": "Feature",
    "geometry": {"type": "Point", "coordinates": [24.9384, 60.1699]},
    "properties": {
        "kind": "no_fly",
        "name": "Fire",
        "reason": "firefighting helicopters",
        "radius_m": 200,
        "valid_until": "2026-12-20T18:00:00Z",
    },
}

RESTRICTION_UPLOAD_RESULT: dict[str, Any] = {
    "city_id": "01a27789672fa4d5ab3e098835643559",
    "version": 2,
    "restriction_count": 2,
}

RESTRICTION_OUT: dict[str, Any] = {
    "type": "Feature",
    "id": "helipad",
    "geometry": {"type": "Point", "coordinates": [24.9395, 60.1702]},
    "properties": {
        "id": "helipad",
        "kind": "altitude_limit",
        "source": "uploaded",
        "name": "Hospital helipad",
        "reason": "approach path",
        "floor_m": 0.0,
        "ceiling_m": None,
        "max_altitude_m": 30.0,
        "radius_m": 120.0,
        "valid_from": None,
        "valid_until": None,
        "active_now": True,
    },
}

RESTRICTION_COLLECTION: dict[str, Any] = {
    "type": "FeatureCollection",
    "altitude_reference": "AGL",
    "city_id": "01a27789672fa4d5ab3e098835643559",
    "version": 2,
    "features": [RESTRICTION_OUT],
}

RESTRICTION_VOLUME4D: dict[str, Any] = {
    "id": "helipad",
    "volumes": [
        {
            "volume": {
                "outline_circle": {
                    "center": {"lng": 24.9395, "lat": 60.1702},
                    "radius": {"value": 120.0, "units": "M"},
                },
                "altitude_lower": {"value": 48.0, "reference": "W84", "units": "M"},
            }
        }
    ],
}

AFFECTED_PLANS: dict[str, Any] = {
    "city_id": "01a27789672fa4d5ab3e098835643559",
    "restriction_id": "01a2778a0c3e5f8b2d7c41e9a0b3c5d7",
    "plans": [
        {
            "plan_id": "01a27789dd5b9c2f7a41e6b08c3d2f15",
            "departure_time": "2026-12-20T15:30:00Z",
            "legs": [
                {
                    "trip": 0,
                    "leg": 1,
                    "from_id": "d1",
                    "to_id": "d2",
                    "departs_at": "2026-12-20T15:31:12Z",
                    "arrives_at": "2026-12-20T15:32:40Z",
                }
            ],
        }
    ],
}

REPLAN_REQUEST: dict[str, Any] = {
    "position": [24.9379, 60.1697, 60.0],
    "time": "2026-12-20T15:34:00Z",
    "completed_stop_ids": ["d1"],
}

REPLAN_CHANGES: dict[str, Any] = {
    "stops_moved": ["d2"],
    "legs_rerouted": [],
    "legs_added": ["position->depot", "depot->d2"],
    "newly_unserved": [
        {
            "id": "d3",
            "reason": "in_restricted_airspace",
            "message": "inside restriction 'fire' (or within 5 m of it), active from the "
            "re-plan on",
        }
    ],
}
