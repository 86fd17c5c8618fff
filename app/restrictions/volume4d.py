"""A restriction as ASTM F3548-21 Volume4Ds (`uas-standards`' types), for a UTM adapter.

The fields map one to one (see `features`), but for the altitudes: F3548 allows only WGS84
ellipsoidal heights (`W84`), while restrictions here are metres above the ground. The caller
gives the ground's ellipsoidal height (`ground_w84_m`); nothing is guessed. A MultiPolygon is
one Volume4D per polygon; a polygon's holes cannot be said in F3548 and are left out (the
Volume4D then covers more than the restriction, never less). An unlimited ceiling has no
`altitude_upper`.
"""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any

import shapely
from implicitdict import StringBasedDateTime
from shapely.geometry import MultiPolygon, Polygon
from uas_standards.astm.f3548.v21.api import (
    Altitude,
    Circle,
    LatLngPoint,
    Radius,
    Time,
    Volume3D,
    Volume4D,
)
from uas_standards.astm.f3548.v21.api import Polygon as OutlinePolygon

from app.restrictions.features import RestrictionKind
from app.restrictions.models import RestrictionRecord


def to_volume4d(record: RestrictionRecord, ground_w84_m: float) -> list[dict[str, Any]]:
    """The restriction's Volume4Ds (plain JSON objects), heights `ground_w84_m` plus AGL."""
    lower = record.max_altitude_m if record.kind == RestrictionKind.ALTITUDE_LIMIT else None
    lower_m = record.floor_m if lower is None else lower
    altitude_lower = Altitude(value=ground_w84_m + lower_m, reference="W84", units="M")
    altitude_upper = (
        None
        if record.ceiling_m is None
        else Altitude(value=ground_w84_m + record.ceiling_m, reference="W84", units="M")
    )
    times: dict[str, Time] = {}
    if record.valid_from is not None:
        times["time_start"] = _time(record.valid_from)
    if record.valid_until is not None:
        times["time_end"] = _time(record.valid_until)
    shape = shapely.from_geojson(record.geometry_json)
    outlines: list[dict[str, Any]]
    if record.radius_m is not None:
        centre = LatLngPoint(lng=shape.x, lat=shape.y)
        outlines = [
            {
                "outline_circle": Circle(
                    center=centre, radius=Radius(value=record.radius_m, units="M")
                )
            }
        ]
    else:
        polygons = list(shape.geoms) if isinstance(shape, MultiPolygon) else [shape]
        outlines = [{"outline_polygon": _polygon(p)} for p in polygons]
    volumes = []
    for outline in outlines:
        bounds: dict[str, Altitude] = {"altitude_lower": altitude_lower}
        if altitude_upper is not None:
            bounds["altitude_upper"] = altitude_upper
        volumes.append(dict(Volume4D(volume=Volume3D(**outline, **bounds), **times)))
    return volumes


def _time(value: datetime) -> Time:
    """RFC 3339 in UTC ('Z'), as F3548 asks."""
    return Time(value=StringBasedDateTime(value.astimezone(UTC)), format="RFC3339")


def _polygon(polygon: Polygon) -> OutlinePolygon:
    """The outer ring's vertices, without the closing repeat (F3548 forbids duplicates)."""
    ring = list(polygon.exterior.coords)[:-1]
    return OutlinePolygon(vertices=[LatLngPoint(lng=float(x), lat=float(y)) for x, y, *_ in ring])
