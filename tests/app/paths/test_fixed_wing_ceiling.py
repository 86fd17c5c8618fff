"""POST /v1/paths with fixed-wing vehicles at the edges of their ranges: never a 500, and
every path answered stays under the ceiling (issue 10, item 7).

A fixed-wing vehicle that pulls up slowly (a vertical radius of hundreds of metres) and
climbs steeply used to get a path its own verifier refused, far above the ceiling: a 500."""

from __future__ import annotations

from typing import Any

import pytest
from fastapi.testclient import TestClient

from tests.app.helpers import assert_problem, city_with_buildings, grid_city, lonlat


@pytest.fixture
def city_id(client: TestClient) -> str:
    return city_with_buildings(client, grid_city(count=3, spacing_m=100, height=40))


def _body(city_id: str, vehicle: dict[str, Any], **options: Any) -> dict[str, Any]:
    return {
        "city_id": city_id,
        "vehicle": {"vertical_takeoff": False, **vehicle},
        "start": lonlat(-160, -160),
        "goal": lonlat(160, 150),
        "options": {"time_budget_s": 5.0, **options},
    }


@pytest.mark.parametrize(
    ("vehicle", "options"),
    [
        ({"min_vertical_radius_m": 500, "max_climb_deg": 60, "max_descent_deg": 60}, {}),
        ({"min_vertical_radius_m": 500, "max_climb_deg": 60}, {"max_altitude_m": 60}),
        ({"min_vertical_radius_m": 200, "max_climb_deg": 60, "max_descent_deg": 60}, {}),
        ({"min_vertical_radius_m": 500, "min_turn_radius_m": 500}, {}),
        ({"min_vertical_radius_m": 500, "max_climb_deg": 2, "max_descent_deg": 2}, {}),
    ],
)
def test_a_slow_pull_up_is_answered_under_the_ceiling(
    client: TestClient, city_id: str, vehicle: dict[str, Any], options: dict[str, Any]
) -> None:
    response = client.post("/v1/paths", json=_body(city_id, vehicle, **options))
    assert response.status_code in (200, 422), response.text
    if response.status_code == 200:
        ceiling = options.get("max_altitude_m", 90.0)
        heights = [position[2] for position in response.json()["geometry"]["coordinates"]]
        assert max(heights) <= ceiling + 0.01


def test_the_issue_vehicle_is_answered_with_a_path(client: TestClient, city_id: str) -> None:
    vehicle = {"min_vertical_radius_m": 500, "max_climb_deg": 60, "max_descent_deg": 60}
    response = client.post("/v1/paths", json=_body(city_id, vehicle))
    assert response.status_code == 200, response.text
    heights = [position[2] for position in response.json()["geometry"]["coordinates"]]
    assert max(heights) <= 90.0 + 0.01


def test_a_vertical_radius_past_its_range_is_refused(client: TestClient, city_id: str) -> None:
    response = client.post("/v1/paths", json=_body(city_id, {"min_vertical_radius_m": 10000}))
    assert_problem(response, 422, "validation_error")
