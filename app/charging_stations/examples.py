"""Examples of charging station bodies, for the OpenAPI document."""

from __future__ import annotations

from typing import Any

STATIONS_UPLOAD: dict[str, Any] = {
    "type": "FeatureCollection",
    "features": [
        {
            "type": "Feature",
            "id": "station-1",
            "geometry": {"type": "Point", "coordinates": [24.9351577, 60.1686883]},
            "properties": {"name": "Demo station 1", "charge_power_w": 500.0, "pads": 2},
        }
    ],
}

STATION_UPLOAD_RESULT: dict[str, Any] = {
    "city_id": "01a27789672fa4d5ab3e098835643559",
    "station_count": 1,
}

STATION_COLLECTION: dict[str, Any] = {
    "type": "FeatureCollection",
    "altitude_reference": "AGL",
    "city_id": "01a27789672fa4d5ab3e098835643559",
    "next_cursor": None,
    "features": [
        {
            "type": "Feature",
            "id": "station-1",
            "geometry": {"type": "Point", "coordinates": [24.93515767, 60.16868828]},
            "properties": {
                "id": "station-1",
                "name": "Demo station 1",
                "charge_power_w": 500.0,
                "swap_s": None,
                "pads": 2,
            },
        }
    ],
}
