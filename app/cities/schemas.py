"""Request and response bodies of the cities domain (separate from the tables)."""

from __future__ import annotations

from datetime import datetime
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from app.common.geojson import ALTITUDE_REFERENCE, Feature, GroundPosition
from app.common.pagination import PageMeta
from app.common.text import SafeName
from app.errors import ErrorItem

CENTER_DESCRIPTION = (
    "Centre of the city's local projection (azimuthal equidistant), [lon, lat]. Fixed for the "
    "city's lifetime: taken from `center` at creation when given, otherwise from the centre of "
    "the bounding box of the first building upload."
)


class CityCreate(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    name: SafeName = Field(min_length=1, max_length=200)
    center: GroundPosition | None = Field(default=None, description=CENTER_DESCRIPTION)


class CityOut(BaseModel):
    id: str
    name: str
    center: list[float] | None = Field(description=CENTER_DESCRIPTION)
    center_source: Literal["given", "first_upload"] | None
    building_version: int = Field(description="Current building version; 0 before any upload.")
    building_count: int
    created_at: datetime


class CityPage(PageMeta):
    items: list[CityOut]


class BuildingUploadResult(BaseModel):
    city_id: str
    version: int = Field(description="The new building version (also the plans' city_version).")
    building_count: int
    skipped: list[ErrorItem] = Field(
        description="Features not stored (only with on_invalid=skip), with the reason for each."
    )
    center: list[float] | None = Field(
        description=CENTER_DESCRIPTION + " None until a building is uploaded."
    )


class BuildingCollection(BaseModel):
    """One page of a city's current buildings. Each feature's properties hold `id`,
    `height_m` (metres above the ground), `height_source` (property, levels or default) and
    `envelope`: the elliptic cylinder the planner keeps clear of (`center` [lon, lat], local
    `center_x_m`/`center_y_m`, `semi_major_m`, `semi_minor_m`, `angle_rad` counter-clockwise
    from east, `roof_m`, `safety_distance_m`)."""

    type: Literal["FeatureCollection"] = "FeatureCollection"
    altitude_reference: Literal["AGL"] = ALTITUDE_REFERENCE
    city_id: str
    version: int
    next_cursor: str | None
    features: list[Feature]


UPLOAD_BODY_SCHEMA: dict[str, Any] = {
    "type": "object",
    "description": (
        "A GeoJSON FeatureCollection (RFC 7946) of Polygon or MultiPolygon features in WGS84 "
        "lon/lat. Heights are metres above the ground, read from the properties."
    ),
    "required": ["type", "features"],
    "properties": {
        "type": {"const": "FeatureCollection"},
        "features": {
            "type": "array",
            "items": {
                "type": "object",
                "required": ["type", "geometry"],
                "properties": {
                    "type": {"const": "Feature"},
                    "id": {"type": ["string", "integer"]},
                    "geometry": {
                        "type": "object",
                        "required": ["type", "coordinates"],
                        "properties": {
                            "type": {"enum": ["Polygon", "MultiPolygon"]},
                            "coordinates": {"type": "array"},
                        },
                    },
                    "properties": {"type": ["object", "null"]},
                },
            },
        },
    },
}
