"""Small builders and assertions shared by the API tests."""

from __future__ import annotations

from typing import Any

import httpx
import numpy as np

from app.cities.projection import LocalProjection

CENTER = (24.9384, 60.1699)
PROJECTION = LocalProjection(*CENTER)


def lonlat(x_m: float, y_m: float) -> list[float]:
    """A [lon, lat] position `x_m` east and `y_m` north of CENTER."""
    lon, lat = PROJECTION.to_wgs84(np.array([x_m]), np.array([y_m]))
    return [float(lon[0]), float(lat[0])]


def box(x_m: float, y_m: float, width_m: float, depth_m: float) -> list[list[list[float]]]:
    """Polygon coordinates of an axis-aligned box (local metres) as lon/lat."""
    corners = [
        (x_m, y_m),
        (x_m + width_m, y_m),
        (x_m + width_m, y_m + depth_m),
        (x_m, y_m + depth_m),
        (x_m, y_m),
    ]
    return [[lonlat(x, y) for x, y in corners]]


def building(
    x_m: float,
    y_m: float,
    size_m: float = 30.0,
    height: Any = 20.0,
    feature_id: str | None = None,
    **properties: Any,
) -> dict[str, Any]:
    feature: dict[str, Any] = {
        "type": "Feature",
        "geometry": {"type": "Polygon", "coordinates": box(x_m, y_m, size_m, size_m)},
        "properties": {"height": height, **properties},
    }
    if feature_id is not None:
        feature["id"] = feature_id
    return feature


def collection(*features: dict[str, Any]) -> dict[str, Any]:
    return {"type": "FeatureCollection", "features": list(features)}


def grid_city(count: int = 3, spacing_m: float = 100.0, height: float = 30.0) -> dict[str, Any]:
    """`count` x `count` 30 m blocks centred on CENTER."""
    offset = -spacing_m * (count - 1) / 2 - 15.0
    return collection(
        *[
            building(
                offset + i * spacing_m, offset + j * spacing_m, height=height, feature_id=f"b{i}{j}"
            )
            for i in range(count)
            for j in range(count)
        ]
    )


def assert_problem(response: httpx.Response, status: int, code: str) -> dict[str, Any]:
    assert response.status_code == status, response.text
    assert response.headers["content-type"].startswith("application/problem+json")
    body: dict[str, Any] = response.json()
    assert body["code"] == code, body
    assert body["status"] == status
    assert "title" in body
    return body


def new_city(client: Any, center: list[float] | None = None) -> str:
    body: dict[str, Any] = {"name": "test city"}
    if center is not None:
        body["center"] = center
    response = client.post("/v1/cities", json=body)
    assert response.status_code == 201, response.text
    city_id: str = response.json()["id"]
    return city_id


def city_with_buildings(client: Any, document: dict[str, Any] | None = None) -> str:
    city_id = new_city(client, list(CENTER))
    response = client.put(f"/v1/cities/{city_id}/buildings", json=document or grid_city())
    assert response.status_code == 200, response.text
    return city_id


def to_local(coordinates: list[list[float]], center: tuple[float, float] = CENTER) -> np.ndarray:
    """[lon, lat, height] positions as (N, 3) local metres of the city centred at `center`."""
    points = np.asarray(coordinates, dtype=float)
    x, y = LocalProjection(*center).to_local(points[:, 0], points[:, 1])
    return np.column_stack([x, y, points[:, 2]])


def min_clearance_m(
    coordinates: list[list[float]], document: dict[str, Any], center: tuple[float, float] = CENTER
) -> float:
    """The core verifier's clearance of a returned path from the uploaded buildings, measured
    independently of the service (buildings reprojected here from the uploaded GeoJSON)."""
    import shapely
    from shapely.geometry import shape

    from core.model import Building
    from core.verify import PrismSet, verify_path

    projection = LocalProjection(*center)
    buildings = [
        Building(
            projection.geometries_to_local(np.array([shape(f["geometry"])]))[0],
            float(f["properties"]["height"]),
            str(i),
        )
        for i, f in enumerate(document["features"])
    ]
    assert all(shapely.is_valid(b.footprint) for b in buildings)
    report = verify_path(to_local(coordinates, center), PrismSet(buildings), vertical_ends=True)
    return report.min_clearance_m
