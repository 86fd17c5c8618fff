"""Fleet plans keep out of the restrictions active during their shifts, and refuse a stop inside
one: the fleet planner must not be a way round the airspace rules."""

from __future__ import annotations

from typing import Any

import pytest
from fastapi.testclient import TestClient

from core import entered_volumes
from tests.app.helpers import (
    assert_problem,
    city_with_buildings,
    collection,
    grid_city,
    lonlat,
    to_local,
)
from tests.app.restrictions.helpers import circle
from tests.app.restrictions.test_planning_with_restrictions import TFR


@pytest.fixture
def city(client: TestClient) -> dict[str, Any]:
    city_id = city_with_buildings(client, grid_city(count=3, spacing_m=100, height=40))
    vehicle_id = client.post("/v1/vehicles", json={"name": "d"}).json()["id"]
    restricted = client.put(
        f"/v1/cities/{city_id}/restrictions", json=collection(circle(0, -50, 25, "tfr"))
    )
    assert restricted.status_code == 200, restricted.text
    return {"city_id": city_id, "vehicle_id": vehicle_id}


def _fleet(city: dict[str, Any], *deliveries: dict[str, Any]) -> dict[str, Any]:
    return {
        "city_id": city["city_id"],
        "vehicles": [{"vehicle_id": city["vehicle_id"], "count": 2}],
        "depot": lonlat(-180, -50),
        "deliveries": list(deliveries),
        "departure_time": "2030-06-01T13:00:00Z",
        "options": {"method": "savings"},
    }


def test_every_fleet_leg_keeps_out_of_an_active_restriction(
    client: TestClient, city: dict[str, Any]
) -> None:
    east = {"id": "east", "location": lonlat(180, -50), "payload_kg": 1.0}
    north = {"id": "north", "location": lonlat(-180, 150), "payload_kg": 1.0}
    response = client.post("/v1/plans", json=_fleet(city, east, north))
    assert response.status_code == 201, response.text
    plan = response.json()
    assert plan["summary"]["served"] == 2
    legs = [f for f in plan["route"]["features"] if f["properties"]["kind"] == "leg"]
    assert legs
    for leg in legs:
        assert entered_volumes(to_local(leg["geometry"]["coordinates"]), [TFR]) == []


def test_a_fleet_delivery_inside_an_active_restriction_is_refused(
    client: TestClient, city: dict[str, Any]
) -> None:
    inside = {"id": "inside", "location": lonlat(0, -50), "payload_kg": 1.0}
    response = client.post("/v1/plans", json=_fleet(city, inside))
    assert_problem(response, 422, "in_restricted_airspace")
    assert response.json()["errors"][0]["id"] == "tfr"


def test_a_fleet_plan_is_not_replanned_but_refused_with_a_code(
    client: TestClient, city: dict[str, Any]
) -> None:
    east = {"id": "east", "location": lonlat(180, -50), "payload_kg": 1.0}
    plan = client.post("/v1/plans", json=_fleet(city, east)).json()
    leg = next(f for f in plan["route"]["features"] if f["properties"]["kind"] == "leg")
    response = client.post(
        f"/v1/plans/{plan['id']}/replan",
        json={
            "position": leg["geometry"]["coordinates"][-1][:2],
            "time": "2030-06-01T13:02:00Z",
            "completed_stop_ids": ["east"],
        },
    )
    assert_problem(response, 422, "fleet_replan_unsupported")
