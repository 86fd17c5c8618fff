"""Examples of path bodies, for the OpenAPI document (the demo city)."""

from __future__ import annotations

from typing import Any

PATH_REQUEST: dict[str, Any] = {
    "city_id": "01a27789672fa4d5ab3e098835643559",
    "vehicle_id": "01a277896791341a3ccc130eed6612b7",
    "start": [24.933537, 60.16788],
    "goal": [24.942795, 60.170304],
    "payload_kg": 1.5,
}

PATH_FEATURE: dict[str, Any] = {
    "type": "Feature",
    "id": "path-a87e248e9fe9108d2455",
    "bbox": [24.933537, 60.16788, 0.0, 24.942795, 60.170304, 60.0],
    "altitude_reference": "AGL",
    "geometry": {
        "type": "LineString",
        "coordinates": [
            [24.933537, 60.16788, 0.0],
            [24.933537, 60.16788, 60.0],
            [24.9390034, 60.1694615, 60.0],
            [24.9411366, 60.1695826, 60.0],
            [24.942795, 60.170304, 60.0],
            [24.942795, 60.170304, 0.0],
        ],
    },
    "properties": {
        "city_id": "01a27789672fa4d5ab3e098835643559",
        "city_version": 1,
        "length_m": 712.54,
        "energy_wh": 13.314,
        "duration_s": 47.5,
        "payload_kg": 1.5,
        "decisions": [
            {
                "action": "fly_around",
                "building_id": "block-3-1",
                "reason": "left of the envelope at 60.0 m",
            },
            {
                "action": "fly_around",
                "building_id": "block-4-2",
                "reason": "right of the envelope at 60.0 m",
            },
            {
                "action": "fly_around",
                "building_id": "block-3-1",
                "reason": "left of the envelope at 60.0 m",
            },
        ],
        "departure_time": "2026-12-20T15:30:00Z",
        "restrictions_avoided": [],
    },
}
"""Positions abridged: a real answer has one at most every 2 m."""
