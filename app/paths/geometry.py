"""Local metres back to GeoJSON: sampled legs as [lon, lat, height] LineStrings."""

from __future__ import annotations

from typing import Any

import numpy as np

from app.cities.projection import LocalProjection
from core import FloatArray

LONLAT_DECIMALS = 8
"""About 1 mm: rounding never moves a sample measurably closer to a building."""
HEIGHT_DECIMALS = 3


def line_string(samples: FloatArray, projection: LocalProjection) -> dict[str, Any]:
    points = np.asarray(samples, dtype=float)
    lon, lat = projection.to_wgs84(points[:, 0], points[:, 1])
    coordinates = np.column_stack(
        [
            np.round(lon, LONLAT_DECIMALS),
            np.round(lat, LONLAT_DECIMALS),
            np.round(np.maximum(points[:, 2], 0.0), HEIGHT_DECIMALS),
        ]
    )
    return {"type": "LineString", "coordinates": coordinates.tolist()}


def point(x_m: float, y_m: float, projection: LocalProjection) -> dict[str, Any]:
    lon, lat = projection.to_wgs84(np.array([x_m]), np.array([y_m]))
    return {
        "type": "Point",
        "coordinates": [
            round(float(lon[0]), LONLAT_DECIMALS),
            round(float(lat[0]), LONLAT_DECIMALS),
        ],
    }
