"""Paths and plans keep out of the restrictions active while they are flown: around them,
only when active, and never from or to a point inside one."""

from __future__ import annotations

import math
from typing import Any

import pytest
import shapely
from fastapi.testclient import TestClient

from core import KeepOutVolume, entered_volumes
from tests.app.helpers import (
    assert_problem,
    city_with_buildings,
    collection,
    grid_city,
    lonlat,
    to_local,
)
from tests.app.restrictions.helpers import circle

LATER = {"valid_from": "2030-06-01T12:00:00Z", "valid_until": "2030-06-01T14:00:00Z"}
TFR = KeepOutVolume(shapely.Point(0, -50).buffer(25), 0.0, math.inf, "tfr")


@pytest.fixture
def city(client: TestClient) -> dict[str, Any]:
    city_id = city_with_buildings(client, grid_city(count=3, spacing_m=100, height=40))
    vehicle_id = client.post("/v1/vehicles", json={"name": "d"}).json()["id"]
    return {"city_id": city_id, "vehicle_id": vehicle_id}


def _restrict(client: TestClient, city: dict[str, Any], *features: dict[str, Any]) -> None:
    response = client.put(f"/v1/cities/{city['city_id']}/restrictions", json=collection(*features))
    assert response.status_code == 200, response.text


def _path(city: dict[str, Any], **changes: Any) -> dict[str, Any]:
    return {
        "city_id": city["city_id"],
        "vehicle_id": city["vehicle_id"],
        "start": lonlat(-180, -50),
        "goal": lonlat(180, -50),
        **changes,
    }


def test_a_path_flies_round_a_no_fly_circle_and_names_it(
    client: TestClient, city: dict[str, Any]
) -> None:
    _restrict(client, city, circle(0, -50, 25, "tfr", name="Fire", reason="helicopters"))
    response = client.post("/v1/paths", json=_path(city))
    assert response.status_code == 200, response.text
    properties = response.json()["properties"]
    assert properties["restrictions_avoided"] == [
        {"id": "tfr", "kind": "no_fly", "name": "Fire", "reason": "helicopters"}
    ]
    assert properties["departure_time"].endswith("Z")
    local = to_local(response.json()["geometry"]["coordinates"])
    assert entered_volumes(local, [TFR]) == []


def test_a_restriction_active_only_later_is_ignored_now_and_avoided_then(
    client: TestClient, city: dict[str, Any]
) -> None:
    _restrict(client, city, circle(0, -50, 25, "tfr", **LATER))
    now = client.post("/v1/paths", json=_path(city)).json()
    assert now["properties"]["restrictions_avoided"] == []
    assert entered_volumes(to_local(now["geometry"]["coordinates"]), [TFR]) == ["tfr"]
    then = client.post("/v1/paths", json=_path(city, departure_time="2030-06-01T13:00:00+01:00"))
    assert then.status_code == 200, then.text
    assert [r["id"] for r in then.json()["properties"]["restrictions_avoided"]] == ["tfr"]
    assert entered_volumes(to_local(then.json()["geometry"]["coordinates"]), [TFR]) == []
    assert then.json()["properties"]["departure_time"] == "2030-06-01T12:00:00Z"


def test_a_start_inside_an_active_no_fly_volume_is_refused(
    client: TestClient, city: dict[str, Any]
) -> None:
    _restrict(client, city, circle(-180, -50, 30, "pad-zone"))
    body = assert_problem(client.post("/v1/paths", json=_path(city)), 422, "in_restricted_airspace")
    assert [(e["field"], e["id"]) for e in body["errors"]] == [("start", "pad-zone")]


def test_a_departure_time_without_a_zone_is_refused(
    client: TestClient, city: dict[str, Any]
) -> None:
    response = client.post("/v1/paths", json=_path(city, departure_time="2030-06-01T13:00:00"))
    assert_problem(response, 422, "validation_error")


def _plan(city: dict[str, Any], **changes: Any) -> dict[str, Any]:
    return {
        "city_id": city["city_id"],
        "vehicle_id": city["vehicle_id"],
        "depot": lonlat(-180, -50),
        "deliveries": [
            {"id": "east", "location": lonlat(180, -50), "payload_kg": 1.0},
            {"id": "north", "location": lonlat(-180, 150), "payload_kg": 1.0},
        ],
        **changes,
    }


def test_a_plan_keeps_out_and_echoes_its_departure_time(
    client: TestClient, city: dict[str, Any]
) -> None:
    _restrict(client, city, circle(0, -50, 25, "tfr"))
    response = client.post("/v1/plans", json=_plan(city, departure_time="2030-06-01T13:00:00Z"))
    assert response.status_code == 201, response.text
    plan = response.json()
    assert plan["status"] == "complete"
    assert plan["departure_time"] == "2030-06-01T13:00:00Z"
    assert [r["id"] for r in plan["summary"]["restrictions_avoided"]] == ["tfr"]
    legs = [f for f in plan["route"]["features"] if f["properties"]["kind"] == "leg"]
    assert legs and all(
        entered_volumes(to_local(leg["geometry"]["coordinates"]), [TFR]) == [] for leg in legs
    )
    assert client.get(f"/v1/plans/{plan['id']}").json()["departure_time"] == plan["departure_time"]


def test_a_delivery_inside_an_active_no_fly_volume_is_refused(
    client: TestClient, city: dict[str, Any]
) -> None:
    _restrict(client, city, circle(180, -50, 20, "zone"))
    body = assert_problem(client.post("/v1/plans", json=_plan(city)), 422, "in_restricted_airspace")
    assert [(e["index"], e["id"]) for e in body["errors"]] == [(0, "zone")]


def test_affected_plans_lists_legs_still_ahead_through_a_new_restriction(
    client: TestClient, city: dict[str, Any]
) -> None:
    future = client.post("/v1/plans", json=_plan(city, departure_time="2030-06-01T13:00:00Z"))
    flown = client.post("/v1/plans", json=_plan(city, departure_time="2020-06-01T13:00:00Z"))
    assert future.status_code == flown.status_code == 201
    url = f"/v1/cities/{city['city_id']}/restrictions"
    on_the_way = client.post(url, json=circle(0, -50, 25)).json()["id"]
    elsewhere = client.post(url, json=circle(150, 150, 10)).json()["id"]
    later = client.post(url, json=circle(0, -50, 25, valid_from="2031-01-01T00:00:00Z"))
    affected = client.get(f"{url}/{on_the_way}/affected-plans")
    assert affected.status_code == 200, affected.text
    [plan] = affected.json()["plans"]
    assert plan["plan_id"] == future.json()["id"]
    assert {(leg["from_id"], leg["to_id"]) for leg in plan["legs"]} <= {
        ("depot", "east"),
        ("east", "depot"),
    }
    assert plan["legs"] and plan["legs"][0]["departs_at"] >= "2030-06-01T13:00:00Z"
    assert client.get(f"{url}/{elsewhere}/affected-plans").json()["plans"] == []
    assert client.get(f"{url}/{later.json()['id']}/affected-plans").json()["plans"] == []
    assert_problem(client.get(f"{url}/nope/affected-plans"), 404, "restriction_not_found")
