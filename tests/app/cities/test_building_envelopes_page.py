"""GET /v1/cities/{id}/buildings shows the envelopes the planner really keeps clear of: a bent
footprint is split into several, exactly as the planner's layer holds them."""

from __future__ import annotations

import numpy as np
import pytest
from fastapi.testclient import TestClient
from shapely.geometry import Polygon

from core.airspace.obstacles import ObstacleIndex
from core.model import Building
from tests.app.helpers import PROJECTION, building, city_with_buildings, collection, lonlat

L_BLOCK = [(0.0, 0.0), (150.0, 0.0), (150.0, 20.0), (20.0, 20.0), (20.0, 110.0), (0.0, 110.0)]


def test_a_bent_block_shows_every_envelope_the_planner_uses(client: TestClient) -> None:
    ring = [lonlat(x, y) for x, y in [*L_BLOCK, L_BLOCK[0]]]
    bent = {
        "type": "Feature",
        "id": "bent",
        "geometry": {"type": "Polygon", "coordinates": [ring]},
        "properties": {"height": 40},
    }
    city_id = city_with_buildings(
        client, collection(building(-200, -200, feature_id="square"), bent)
    )
    for safety_distance_m in (5.0, 20.0):
        page = client.get(
            f"/v1/cities/{city_id}/buildings", params={"safety_distance_m": safety_distance_m}
        ).json()
        shown = {f["id"]: f["properties"]["envelopes"] for f in page["features"]}
        assert "envelope" not in page["features"][0]["properties"]
        assert len(shown["square"]) == 1
        # The planner's own layer, built here from the footprint in local metres.
        footprint = PROJECTION.geometries_to_local(np.array([Polygon(ring)], dtype=object))[0]
        layer = ObstacleIndex([Building(footprint, 40.0, "bent")]).layer(safety_distance_m)
        assert len(layer) == (2 if safety_distance_m == 5.0 else 1)  # split at 5 m
        assert len(shown["bent"]) == len(layer)
        for envelope, held in zip(shown["bent"], layer.envelopes, strict=True):
            assert envelope["center_x_m"] == pytest.approx(held.center_x_m, abs=1e-6)
            assert envelope["center_y_m"] == pytest.approx(held.center_y_m, abs=1e-6)
            assert envelope["semi_major_m"] == pytest.approx(held.semi_major_m, abs=1e-6)
            assert envelope["semi_minor_m"] == pytest.approx(held.semi_minor_m, abs=1e-6)
            assert envelope["angle_rad"] == pytest.approx(held.angle_rad, abs=1e-9)
            assert (envelope["roof_m"], envelope["safety_distance_m"]) == (40.0, safety_distance_m)
            lon, lat = PROJECTION.to_wgs84(np.array([held.center_x_m]), np.array([held.center_y_m]))
            assert envelope["center"] == pytest.approx([lon[0], lat[0]], abs=1e-7)
