"""GeoJSON (RFC 7946) pieces shared by requests and responses.

Positions are ``[lon, lat]`` or ``[lon, lat, height]`` in WGS84 degrees; a height is metres
above the ground (AGL), never above the ellipsoid or sea level, and a position without one is on
the ground. Every FeatureCollection the service returns says so with the foreign member
``"altitude_reference": "AGL"``.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import AfterValidator, BaseModel, Field

ALTITUDE_REFERENCE: Literal["AGL"] = "AGL"
MAX_POSITION_HEIGHT_M = 10_000.0
POSITION_DESCRIPTION = (
    "[lon, lat] or [lon, lat, height]: WGS84 degrees; height in metres above the ground (AGL), "
    "0 when omitted."
)


def _check_position(value: list[float]) -> list[float]:
    if not all(math.isfinite(v) for v in value):
        raise ValueError("coordinates must be finite numbers")
    lon, lat = value[0], value[1]
    if not -180.0 <= lon <= 180.0:
        raise ValueError(f"longitude {lon} is outside [-180, 180]")
    if not -90.0 <= lat <= 90.0:
        raise ValueError(f"latitude {lat} is outside [-90, 90]")
    if len(value) == 3 and not 0.0 <= value[2] <= MAX_POSITION_HEIGHT_M:
        raise ValueError(f"height {value[2]} m AGL is outside [0, {MAX_POSITION_HEIGHT_M:g}]")
    return value


Position = Annotated[
    list[float],
    Field(min_length=2, max_length=3, description=POSITION_DESCRIPTION),
    AfterValidator(_check_position),
]

GroundPosition = Annotated[
    list[float],
    Field(min_length=2, max_length=2, description="[lon, lat] in WGS84 degrees, on the ground."),
    AfterValidator(_check_position),
]


class Geometry(BaseModel):
    """Any GeoJSON geometry (documented loosely: the service emits Point, LineString, Polygon
    and MultiPolygon)."""

    type: str
    coordinates: Any


class Feature(BaseModel):
    type: Literal["Feature"] = "Feature"
    id: str | int | None = None
    geometry: Geometry | None
    properties: dict[str, Any] | None


class FeatureCollection(BaseModel):
    type: Literal["FeatureCollection"] = "FeatureCollection"
    altitude_reference: Literal["AGL"] = Field(
        default=ALTITUDE_REFERENCE, description="Heights are metres above the ground."
    )
    features: list[Feature]
