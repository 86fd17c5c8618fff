"""A small synthetic demo city, generated in code so a fresh machine needs no data files:
a 6 x 5 grid of blocks (30 buildings, 10-85 m tall) on 90 m centres with 40-60 m wide streets,
three charging stations at street crossings, and a default delivery drone.

Seeding is idempotent: the demo city and vehicle have the fixed ids `demo` and belong to the
tenant `default`, and a city that already has buildings is left alone.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from sqlalchemy.orm import Session

from app.auth.models import DEFAULT_TENANT_ID
from app.charging_stations.service import StationService
from app.cities.buildings import BuildingService
from app.cities.geojson_import import HeightRule
from app.cities.projection import LocalProjection
from app.cities.repository import CityRepository
from app.cities.schemas import CityCreate
from app.cities.service import CityService
from app.resources import Resources
from app.vehicles.repository import VehicleRepository
from app.vehicles.schemas import VehicleCreate
from app.vehicles.service import VehicleService

DEMO_ID = "demo"
DEMO_CENTER = (24.9384, 60.1699)
SPACING_M = 90.0
COLUMNS, ROWS = 6, 5


def _ring(
    projection: LocalProjection, x: float, y: float, width: float, depth: float
) -> list[list[float]]:
    xs = np.array([x, x + width, x + width, x, x])
    ys = np.array([y, y, y + depth, y + depth, y])
    lon, lat = projection.to_wgs84(xs, ys)
    return [[round(float(a), 8), round(float(b), 8)] for a, b in zip(lon, lat, strict=True)]


def demo_buildings() -> dict[str, Any]:
    """The demo city's buildings as a GeoJSON FeatureCollection (property `height`, m)."""
    projection = LocalProjection(*DEMO_CENTER)
    features = []
    origin_x = -SPACING_M * (COLUMNS - 1) / 2
    origin_y = -SPACING_M * (ROWS - 1) / 2
    for column in range(COLUMNS):
        for row in range(ROWS):
            k = column * ROWS + row
            width, depth = 30.0 + 10.0 * (k % 3), 30.0 + 10.0 * ((k // 3) % 3)
            x = origin_x + column * SPACING_M - width / 2
            y = origin_y + row * SPACING_M - depth / 2
            features.append(
                {
                    "type": "Feature",
                    "id": f"block-{column}-{row}",
                    "geometry": {
                        "type": "Polygon",
                        "coordinates": [_ring(projection, x, y, width, depth)],
                    },
                    "properties": {"height": 10.0 + (k * 37) % 76},
                }
            )
    return {"type": "FeatureCollection", "features": features}


def demo_stations() -> dict[str, Any]:
    """Three charging stations in the streets between blocks."""
    projection = LocalProjection(*DEMO_CENTER)
    crossings = [
        (-SPACING_M * 2, -SPACING_M * 1.5),
        (SPACING_M * 0.5, SPACING_M * 1.5),
        (SPACING_M * 2.5, -SPACING_M * 0.5),
    ]
    features = []
    for number, (x, y) in enumerate(crossings, start=1):
        lon, lat = projection.to_wgs84(np.array([x]), np.array([y]))
        features.append(
            {
                "type": "Feature",
                "id": f"station-{number}",
                "geometry": {
                    "type": "Point",
                    "coordinates": [round(float(lon[0]), 8), round(float(lat[0]), 8)],
                },
                "properties": {"name": f"Demo station {number}"},
            }
        )
    return {"type": "FeatureCollection", "features": features}


def seed_demo(session: Session, resources: Resources) -> bool:
    """Create the demo city, its buildings and stations, and the demo vehicle unless they
    exist. Returns True when something was created."""
    created = False
    tenant = DEFAULT_TENANT_ID
    city = CityRepository(session).get(DEMO_ID, tenant)
    if city is None:
        CityService(session, resources, tenant).create(
            CityCreate(name="Demo city", center=list(DEMO_CENTER)), city_id=DEMO_ID
        )
        city = CityRepository(session).get(DEMO_ID, tenant)
        created = True
    assert city is not None
    if city.building_version == 0:
        rule = HeightRule(
            "height",
            "building:levels",
            resources.settings.storey_height_m,
            None,
            resources.settings.max_building_height_m,
        )
        BuildingService(session, resources, tenant).upload(
            DEMO_ID, demo_buildings(), rule, None, False
        )
        StationService(session, resources, tenant).replace(DEMO_ID, demo_stations())
        created = True
    if VehicleRepository(session).get(DEMO_ID, tenant) is None:
        VehicleService(session, tenant).create(VehicleCreate(name="Demo drone"), vehicle_id=DEMO_ID)
        created = True
    return created
