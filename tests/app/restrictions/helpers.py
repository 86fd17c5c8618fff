"""Restriction features for the API tests (local metres of the test city)."""

from __future__ import annotations

from typing import Any

from tests.app.helpers import box, lonlat


def circle(
    x_m: float, y_m: float, radius_m: Any, feature_id: str | None = None, **props: Any
) -> dict[str, Any]:
    feature: dict[str, Any] = {
        "type": "Feature",
        "geometry": {"type": "Point", "coordinates": lonlat(x_m, y_m)},
        "properties": {"radius_m": radius_m, **props},
    }
    if feature_id is not None:
        feature["id"] = feature_id
    return feature


def area(
    x_m: float,
    y_m: float,
    width_m: float,
    depth_m: float,
    feature_id: str | None = None,
    **props: Any,
) -> dict[str, Any]:
    feature: dict[str, Any] = {
        "type": "Feature",
        "geometry": {"type": "Polygon", "coordinates": box(x_m, y_m, width_m, depth_m)},
        "properties": props,
    }
    if feature_id is not None:
        feature["id"] = feature_id
    return feature
