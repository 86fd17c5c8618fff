"""POST /v1/plans/{id}/replan: the flown part kept exactly, the rest planned afresh round the
restrictions active now, and what changed."""

from __future__ import annotations

from typing import Any

import pytest
from fastapi.testclient import TestClient

from core import entered_volumes
from tests.app.helpers import assert_problem, city_with_buildings, grid_city, lonlat, to_local
from tests.app.restrictions.helpers import circle
from tests.app.restrictions.test_planning_with_restrictions import TFR


@pytest.fixture
def city(client: TestClient) -> dict[str, Any]:
    city_id = city_with_buildings(client, grid_city(count=3, spacing_m=100, height=40))
    vehicle_id = client.post("/v1/vehicles", json={"name": "d"}).json()["id"]
    return {"city_id": city_id, "vehicle_id": vehicle_id}


def _plan(client: TestClient, city: dict[str, Any]) -> dict[str, Any]:
    response = client.post(
        "/v1/plans",
        json={
            "city_id": city["city_id"],
            "vehicle_id": city["vehicle_id"],
            "depot": lonlat(-180, -50),
            "deliveries": [
                {"id": "north", "location": lonlat(-180, 150), "payload_kg": 1.0},
                {"id": "east", "location": lonlat(180, -50), "payload_kg": 1.0},
            ],
            "departure_time": "2030-06-01T13:00:00Z",
            "options": {"method": "savings"},
        },
    )
    assert response.status_code == 201, response.text
    plan: dict[str, Any] = response.json()
    return plan


def _legs(plan: dict[str, Any]) -> list[dict[str, Any]]:
    return [f for f in plan["route"]["features"] if f["properties"]["kind"] == "leg"]


def test_replan_keeps_the_flown_part_and_flies_the_rest_round_a_new_restriction(
    client: TestClient, city: dict[str, Any]
) -> None:
    old = _plan(client, city)
    first_leg = _legs(old)[0]
    first = first_leg["properties"]["to_id"]
    posted = client.post(f"/v1/cities/{city['city_id']}/restrictions", json=circle(0, -50, 25))
    assert posted.status_code == 201, posted.text
    at = first_leg["geometry"]["coordinates"][-1]
    response = client.post(
        f"/v1/plans/{old['id']}/replan",
        json={"position": at[:2], "time": "2030-06-01T13:02:00Z", "completed_stop_ids": [first]},
    )
    assert response.status_code == 201, response.text
    new = response.json()
    assert new["replaces_plan_id"] == old["id"] and new["id"] != old["id"]
    assert response.headers["Location"] == f"/v1/plans/{new['id']}"
    # The flown leg is kept exactly, positions and figures.
    kept = _legs(new)[0]
    assert kept["geometry"] == first_leg["geometry"]
    assert kept["properties"] == first_leg["properties"]
    # Every leg after it keeps out of the restriction active now.
    for leg in _legs(new)[1:]:
        assert entered_volumes(to_local(leg["geometry"]["coordinates"]), [TFR]) == []
    assert new["summary"]["served"] == 2 and new["status"] == "complete"
    assert [r["id"] for r in new["summary"]["restrictions_avoided"]] == [posted.json()["id"]]
    changes = new["changes"]
    assert changes["newly_unserved"] == []
    assert set(changes) == {"stops_moved", "legs_rerouted", "legs_added", "newly_unserved"}
    assert client.get(f"/v1/plans/{new['id']}").status_code == 200


def test_a_delivery_inside_a_new_no_fly_volume_is_reported_unserved_with_its_reason(
    client: TestClient, city: dict[str, Any]
) -> None:
    old = _plan(client, city)
    url = f"/v1/cities/{city['city_id']}/restrictions"
    zone = client.post(url, json=circle(180, -50, 20)).json()["id"]
    response = client.post(
        f"/v1/plans/{old['id']}/replan",
        json={"position": lonlat(-180, -50), "time": "2030-06-01T12:59:00Z"},
    )
    assert response.status_code == 201, response.text
    new = response.json()
    assert new["status"] == "partial" and new["summary"]["served"] == 1
    [dropped] = new["changes"]["newly_unserved"]
    assert dropped["id"] == "east" and dropped["reason"] == "in_restricted_airspace"
    assert zone in dropped["message"]
    assert new["unserved"] == [dropped]
    assert {leg["properties"]["to_id"] for leg in _legs(new)} == {"north", "depot"}


def test_completed_stops_must_be_the_plans_own_and_in_order(
    client: TestClient, city: dict[str, Any]
) -> None:
    old = _plan(client, city)
    url = f"/v1/plans/{old['id']}/replan"
    body = {"position": lonlat(-180, -50), "time": "2030-06-01T13:02:00Z"}
    unknown = client.post(url, json={**body, "completed_stop_ids": ["nope"]})
    assert_problem(unknown, 422, "validation_error")
    second = _legs(old)[1]["properties"]["to_id"]
    skipped = client.post(url, json={**body, "completed_stop_ids": [second]})
    assert_problem(skipped, 422, "validation_error")
    assert_problem(client.post("/v1/plans/nope/replan", json=body), 404, "plan_not_found")
