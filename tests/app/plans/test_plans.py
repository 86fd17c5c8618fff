"""POST /v1/plans and reading plans back: trips, stops, unserved deliveries with reasons,
verified legs, and refused jobs."""

from __future__ import annotations

from typing import Any

import pytest
from fastapi.testclient import TestClient

from tests.app.helpers import (
    assert_problem,
    city_with_buildings,
    collection,
    grid_city,
    lonlat,
    min_clearance_m,
)

DOCUMENT = grid_city(count=3, spacing_m=120, height=35)


@pytest.fixture
def city(client: TestClient) -> dict[str, Any]:
    city_id = city_with_buildings(client, DOCUMENT)
    stations = collection(
        {
            "type": "Feature",
            "id": "s1",
            "properties": {"name": "S1"},
            "geometry": {"type": "Point", "coordinates": lonlat(60, 60)},
        }
    )
    client.put(f"/v1/cities/{city_id}/charging-stations", json=stations)
    vehicle_id = client.post("/v1/vehicles", json={}).json()["id"]
    return {"city_id": city_id, "vehicle_id": vehicle_id}


def _job(
    city: dict[str, Any], deliveries: list[dict[str, Any]] | None = None, **changes: Any
) -> dict[str, Any]:
    job = {
        "city_id": city["city_id"],
        "vehicle_id": city["vehicle_id"],
        "depot": lonlat(-180, -180),
        "deliveries": deliveries
        if deliveries is not None
        else [
            {"id": "c1", "location": lonlat(180, 180), "payload_kg": 1.0},
            {"id": "c2", "location": lonlat(-60, 180), "payload_kg": 2.0},
            {"id": "c3", "location": lonlat(180, -60), "payload_kg": 1.5},
        ],
        "options": {"method": "savings"},
    }
    job.update(changes)
    return job


def test_plan_round_trip_with_verified_legs(client: TestClient, city: dict[str, Any]) -> None:
    response = client.post("/v1/plans", json=_job(city))
    assert response.status_code == 201, response.text
    plan = response.json()
    assert plan["status"] == "complete" and plan["unserved"] == []
    assert plan["city_version"] == 1
    summary = plan["summary"]
    assert summary["served"] == 3 and summary["trips"] >= 1
    assert summary["total_energy_wh"] > 0 and summary["total_distance_m"] > 0
    route = plan["route"]
    assert route["altitude_reference"] == "AGL"
    legs = [f for f in route["features"] if f["geometry"]["type"] == "LineString"]
    stops = [f for f in route["features"] if f["geometry"]["type"] == "Point"]
    assert {s["properties"]["kind"] for s in stops} >= {"depot", "customer"}
    assert sorted(
        s["properties"]["id"] for s in stops if s["properties"]["kind"] == "customer"
    ) == ["c1", "c2", "c3"]
    assert all("energy_since_charge_wh" in s["properties"] for s in stops)
    assert sum(leg["properties"]["length_m"] for leg in legs) == pytest.approx(
        summary["total_distance_m"], rel=1e-6
    )
    for leg in legs:
        assert min_clearance_m(leg["geometry"]["coordinates"], DOCUMENT) >= 5.0 - 0.01
    assert client.get(f"/v1/plans/{plan['id']}").json() == plan
    geo = client.get(f"/v1/plans/{plan['id']}/route")
    assert geo.headers["content-type"].startswith("application/geo+json")
    assert geo.json() == route


def test_default_method(client: TestClient, city: dict[str, Any]) -> None:
    job = _job(city)
    del job["options"]
    response = client.post("/v1/plans", json=job)
    assert response.status_code == 201, response.text
    assert response.json()["status"] == "complete"


def test_unserved_deliveries_have_reasons(client: TestClient, city: dict[str, Any]) -> None:
    deliveries = [
        {"id": "ok", "location": lonlat(180, 180), "payload_kg": 1.0},
        {"id": "inside", "location": lonlat(0, 0), "payload_kg": 1.0},
        {"id": "heavy", "location": lonlat(-60, 180), "payload_kg": 50.0},
    ]
    response = client.post("/v1/plans", json=_job(city, deliveries))
    assert response.status_code == 201, response.text
    plan = response.json()
    assert plan["status"] == "partial"
    reasons = {u["id"]: u["reason"] for u in plan["unserved"]}
    assert reasons == {"inside": "in_safety_zone", "heavy": "payload_too_heavy"}
    assert plan["summary"]["served"] == 1 and plan["summary"]["unserved"] == 2


def test_nothing_servable_is_infeasible(client: TestClient, city: dict[str, Any]) -> None:
    deliveries = [{"id": "inside", "location": lonlat(0, 0), "payload_kg": 1.0}]
    plan = client.post("/v1/plans", json=_job(city, deliveries)).json()
    assert plan["status"] == "infeasible" and plan["summary"]["trips"] == 0


def test_depot_inside_a_building(client: TestClient, city: dict[str, Any]) -> None:
    body = assert_problem(
        client.post("/v1/plans", json=_job(city, depot=lonlat(0, 0))), 422, "depot_in_safety_zone"
    )
    assert body["errors"][0]["id"] == "b11"


def test_too_many_deliveries(make_client: Any) -> None:
    client = make_client(max_deliveries_per_plan=2)
    city_id = city_with_buildings(client, DOCUMENT)
    vehicle_id = client.post("/v1/vehicles", json={}).json()["id"]
    response = client.post("/v1/plans", json=_job({"city_id": city_id, "vehicle_id": vehicle_id}))
    assert_problem(response, 422, "too_many_deliveries")


def test_duplicate_delivery_ids(client: TestClient, city: dict[str, Any]) -> None:
    deliveries = [
        {"id": "a", "location": lonlat(180, 180), "payload_kg": 1},
        {"id": "a", "location": lonlat(-60, 180), "payload_kg": 1},
    ]
    body = assert_problem(
        client.post("/v1/plans", json=_job(city, deliveries)), 422, "duplicate_delivery_id"
    )
    assert body["errors"] == [
        {
            "index": 1,
            "id": "a",
            "reason": "duplicate_id",
            "message": "id used by an earlier delivery",
        }
    ]


@pytest.mark.parametrize(
    "changes",
    [
        {"deliveries": []},
        {"deliveries": [{"id": "x", "location": [200, 0], "payload_kg": 1}]},
        {"deliveries": [{"id": "x", "location": [24.9, 60.1, 10], "payload_kg": 1}]},
        {"deliveries": [{"id": "x", "location": [24.9, 60.1], "payload_kg": -1}]},
        {"deliveries": [{"id": "", "location": [24.9, 60.1], "payload_kg": 1}]},
        {"deliveries": [{"location": [24.9, 60.1], "payload_kg": 1}]},
        {"depot": [24.9, 91]},
        {"options": {"method": "magic"}},
        {"options": {"reserve_wh": -5}},
        {"vehicle": {"empty_mass_kg": -1}},
    ],
)
def test_invalid_jobs(client: TestClient, city: dict[str, Any], changes: dict[str, Any]) -> None:
    assert_problem(client.post("/v1/plans", json=_job(city, **changes)), 422, "validation_error")


def test_reserve_leaving_no_battery(client: TestClient, city: dict[str, Any]) -> None:
    job = _job(city, options={"method": "savings", "reserve_wh": 2000})
    assert_problem(client.post("/v1/plans", json=job), 422, "validation_error")


def test_unknown_ids(client: TestClient, city: dict[str, Any]) -> None:
    assert_problem(client.post("/v1/plans", json=_job(city, city_id="none")), 404, "city_not_found")
    assert_problem(
        client.post("/v1/plans", json=_job(city, vehicle_id="none")), 404, "vehicle_not_found"
    )
    assert_problem(client.get("/v1/plans/none"), 404, "plan_not_found")
    assert_problem(client.get("/v1/plans/none/route"), 404, "plan_not_found")


def test_metrics_count_plans(client: TestClient, city: dict[str, Any]) -> None:
    client.post("/v1/plans", json=_job(city))
    client.post("/v1/plans", json=_job(city, depot=lonlat(0, 0)))
    text = client.get("/metrics").text
    assert 'planner_plans_total{outcome="complete"} 1.0' in text
    assert 'planner_plans_total{outcome="depot_in_safety_zone"} 1.0' in text


def test_charging_stops_keep_the_battery_within_its_limit(client: TestClient) -> None:
    from app.demo import DEMO_CENTER, demo_buildings, demo_stations

    city_id = client.post("/v1/cities", json={"name": "demo", "center": list(DEMO_CENTER)}).json()[
        "id"
    ]
    client.put(f"/v1/cities/{city_id}/buildings", json=demo_buildings())
    client.put(f"/v1/cities/{city_id}/charging-stations", json=demo_stations())
    battery_wh = 40.0
    job = {
        "city_id": city_id,
        "vehicle": {"battery_wh": battery_wh},
        "depot": [24.933537, 60.16788],
        "deliveries": [
            {"id": "p1", "location": [24.939211, 60.171112], "payload_kg": 2},
            {"id": "p2", "location": [24.942795, 60.170304], "payload_kg": 1},
            {"id": "p3", "location": [24.934797, 60.171103], "payload_kg": 1.5},
        ],
        "options": {"method": "savings"},
    }
    plan = client.post("/v1/plans", json=job).json()
    assert plan["status"] == "complete" and plan["summary"]["charging_stops"] >= 1
    stops = [f["properties"] for f in plan["route"]["features"] if f["geometry"]["type"] == "Point"]
    assert any(stop["kind"] == "charging_station" for stop in stops)
    assert max(stop["energy_since_charge_wh"] for stop in stops) <= battery_wh
    assert plan["vehicle_id"] is None
