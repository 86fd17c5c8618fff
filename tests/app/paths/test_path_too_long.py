"""`path_too_long` (issue 10, item 1): a path far longer than its leg is refused with both
figures, and in a plan the delivery it would serve is unserved with a reason, never a 500."""

from __future__ import annotations

from typing import Any

import pytest
from fastapi.testclient import TestClient

from app.errors import CATALOGUE
from tests.app.helpers import assert_problem, box, city_with_buildings, collection, lonlat

WALL = {
    "type": "Feature",
    "id": "wall",
    "geometry": {"type": "Polygon", "coordinates": box(-1000.0, 10.0, 2000.0, 10.0)},
    "properties": {"height": 200.0},
}
"""A 2 km wall above the ceiling: from 10 m on one side of it to 20 m on the other is 2 km."""


@pytest.fixture
def walled(client: TestClient) -> dict[str, str]:
    city_id = city_with_buildings(client, collection(WALL))
    vehicle_id = client.post("/v1/vehicles", json={"name": "d"}).json()["id"]
    return {"city_id": city_id, "vehicle_id": vehicle_id}


def test_a_path_round_a_long_wall_is_path_too_long(
    client: TestClient, walled: dict[str, str]
) -> None:
    body = {**walled, "start": lonlat(0.0, 0.0), "goal": lonlat(0.0, 40.0)}
    problem = assert_problem(client.post("/v1/paths", json=body), 422, "path_too_long")
    assert problem["length_m"] > problem["max_length_m"] > 0
    assert problem["errors"][0]["reason"] == "path_too_long"
    assert "path_too_long" in CATALOGUE
    page = client.get("/problems/path_too_long")
    assert page.status_code == 200


def test_a_path_along_the_wall_is_planned(client: TestClient, walled: dict[str, str]) -> None:
    body = {**walled, "start": lonlat(0.0, 0.0), "goal": lonlat(-900.0, 60.0)}
    response = client.post("/v1/paths", json=body)
    assert response.status_code == 200, response.text


def test_in_a_plan_the_delivery_behind_the_wall_is_unserved(
    client: TestClient, walled: dict[str, str]
) -> None:
    job: dict[str, Any] = {
        **walled,
        "depot": lonlat(0.0, 0.0),
        "deliveries": [
            {"id": "behind", "location": lonlat(0.0, 40.0), "payload_kg": 1.0},
            {"id": "along", "location": lonlat(-900.0, 60.0), "payload_kg": 1.0},
        ],
        "options": {"method": "savings"},
    }
    response = client.post("/v1/plans", json=job)
    assert response.status_code == 201, response.text
    plan = response.json()
    assert plan["status"] == "partial"
    unserved = {item["id"]: item for item in plan["unserved"]}
    assert set(unserved) == {"behind"}
    assert unserved["behind"]["reason"] == "no_leg"
    assert "m long" in unserved["behind"]["message"]
