"""Examples of the cities domain's bodies, for the OpenAPI document (taken from the demo city)."""

from __future__ import annotations

from typing import Any

CITY_CREATE: dict[str, Any] = {"name": "Helsinki centre", "center": [24.9384, 60.1699]}

CITY_OUT: dict[str, Any] = {
    "id": "01a27789672fa4d5ab3e098835643559",
    "name": "Helsinki centre",
    "center": [24.9384, 60.1699],
    "center_source": "given",
    "building_version": 1,
    "building_count": 30,
    "created_at": "2026-12-15T02:30:23.279156Z",
}

BUILDINGS_UPLOAD: dict[str, Any] = {
    "type": "FeatureCollection",
    "features": [
        {
            "type": "Feature",
            "id": "block-0-0",
            "geometry": {
                "type": "Polygon",
                "coordinates": [
                    [
                        [24.934077, 60.1681497],
                        [24.9346174, 60.1681497],
                        [24.9346173, 60.168419],
                        [24.9340769, 60.168419],
                        [24.934077, 60.1681497],
                    ]
                ],
            },
            "properties": {"height": 10.0},
        },
        {
            "type": "Feature",
            "id": "block-0-1",
            "geometry": {
                "type": "Polygon",
                "coordinates": [
                    [
                        [24.9338, 60.1688],
                        [24.9348, 60.1688],
                        [24.9348, 60.1693],
                        [24.9338, 60.1693],
                        [24.9338, 60.1688],
                    ],
                    [
                        [24.9341, 60.1689],
                        [24.9341, 60.1692],
                        [24.9345, 60.1692],
                        [24.9345, 60.1689],
                        [24.9341, 60.1689],
                    ],
                ],
            },
            "properties": {"building:levels": 6},
        },
    ],
}
"""Two small blocks, one with a courtyard; heights in metres above the ground."""

UPLOAD_RESULT: dict[str, Any] = {
    "city_id": "01a27789672fa4d5ab3e098835643559",
    "version": 1,
    "building_count": 2,
    "skipped": [],
    "repairs": [],
    "center": [24.9384, 60.1699],
}

BUILDING_COLLECTION: dict[str, Any] = {
    "type": "FeatureCollection",
    "altitude_reference": "AGL",
    "city_id": "01a27789672fa4d5ab3e098835643559",
    "version": 1,
    "next_cursor": "1i0",
    "features": [
        {
            "type": "Feature",
            "id": "block-0-0",
            "geometry": {
                "type": "Polygon",
                "coordinates": [
                    [
                        [24.93407697, 60.16814972],
                        [24.93461735, 60.16814974],
                        [24.93461732, 60.168419],
                        [24.93407693, 60.16841898],
                        [24.93407697, 60.16814972],
                    ]
                ],
            },
            "properties": {
                "id": "block-0-0",
                "height_m": 10.0,
                "height_source": "property",
                "min_height_m": 0.0,
                "envelopes": [
                    {
                        "center": [24.93434714, 60.16828436],
                        "center_x_m": -225.0,
                        "center_y_m": -180.0,
                        "semi_major_m": 26.22,
                        "semi_minor_m": 26.22,
                        "angle_rad": 0.2699,
                        "roof_m": 10.0,
                        "safety_distance_m": 5.0,
                    }
                ],
            },
        }
    ],
}

BUILDING_VERSION: dict[str, Any] = {
    "city_id": "01a27789672fa4d5ab3e098835643559",
    "version": 2,
    "building_count": 2,
    "skipped_count": 0,
    "created_at": "2026-12-15T09:30:00+00:00",
    "repairs": [
        {
            "index": 1,
            "id": "block-0-1",
            "reason": "missing_height",
            "message": "no usable height: the operator's default_height_m of 12 m",
            "action": "default_height",
        }
    ],
}
"""An on_invalid=skip upload in which one building had no height."""

COVERAGE_POLYGON: dict[str, Any] = {
    "type": "Polygon",
    "coordinates": [
        [
            [24.9290, 60.1650],
            [24.9480, 60.1650],
            [24.9480, 60.1745],
            [24.9290, 60.1745],
            [24.9290, 60.1650],
        ]
    ],
}
"""An operator's coverage: the blocks between the harbour and the railway station."""

COVERAGE: dict[str, Any] = {
    "type": "Feature",
    "id": "coverage-01a27789672fa4d5ab3e098835643559",
    "geometry": COVERAGE_POLYGON,
    "properties": {
        "city_id": "01a27789672fa4d5ab3e098835643559",
        "source": "uploaded",
        "building_version": 2,
        "margin_m": None,
        "area_m2": 1113000.0,
    },
}
