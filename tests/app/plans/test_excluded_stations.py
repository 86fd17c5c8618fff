"""A plan never silently uses a charging station it must not: one inside a building's safety
zone at the plan's own safety distance, or outside the coverage of the day, is left out and
listed in `excluded_stations` (answered and stored)."""

from __future__ import annotations

from typing import Any

from fastapi.testclient import TestClient

from tests.app.helpers import city_with_buildings, collection, grid_city, lonlat


def _station(station_id: str, x_m: float, y_m: float) -> dict[str, Any]:
    return {
        "type": "Feature",
        "id": station_id,
        "properties": {},
        "geometry": {"type": "Point", "coordinates": lonlat(x_m, y_m)},
    }


def _job(city_id: str, vehicle_id: str, safety_distance_m: float) -> dict[str, Any]:
    return {
        "city_id": city_id,
        "vehicle_id": vehicle_id,
        "depot": lonlat(-180, -180),
        "deliveries": [{"id": "c1", "location": lonlat(180, 180), "payload_kg": 1.0}],
        "options": {"method": "savings", "safety_distance_m": safety_distance_m},
    }


def test_stations_unusable_for_this_plan_are_excluded_and_listed(client: TestClient) -> None:
    city_id = city_with_buildings(client, grid_city(count=3, spacing_m=120, height=35))
    # "near" is 12 m east of the central block: fine at 5 m, inside the zone at 20 m.
    stations = collection(_station("near", 27, 0), _station("street", 60, -60))
    response = client.put(f"/v1/cities/{city_id}/charging-stations", json=stations)
    assert response.status_code == 200, response.text
    vehicle_id = client.post("/v1/vehicles", json={}).json()["id"]

    at_5 = client.post("/v1/plans", json=_job(city_id, vehicle_id, 5.0)).json()
    assert at_5["excluded_stations"] == []
    at_20 = client.post("/v1/plans", json=_job(city_id, vehicle_id, 20.0))
    assert at_20.status_code == 201, at_20.text
    plan = at_20.json()
    assert [(e["id"], e["reason"]) for e in plan["excluded_stations"]] == [
        ("near", "in_safety_zone")
    ]
    stops = {f["properties"]["id"] for f in plan["route"]["features"] if "id" in f["properties"]}
    assert "near" not in stops
    assert (
        client.get(f"/v1/plans/{plan['id']}").json()["excluded_stations"]
        == plan["excluded_stations"]
    )

    # A coverage uploaded later that leaves "street" outside: excluded too, not flown to.
    ring = [lonlat(x, y) for x, y in [(-250, -250), (250, -250), (250, 250), (-250, 250)]]
    ring.append(ring[0])
    wedge = {
        "type": "Polygon",
        "coordinates": [
            ring,
            [lonlat(x, y) for x, y in [(40, -80), (80, -80), (80, -40), (40, -40), (40, -80)]],
        ],
    }
    assert client.put(f"/v1/cities/{city_id}/coverage", json=wedge).status_code == 200
    later = client.post("/v1/plans", json=_job(city_id, vehicle_id, 5.0)).json()
    assert [(e["id"], e["reason"]) for e in later["excluded_stations"]] == [
        ("street", "outside_coverage")
    ]
