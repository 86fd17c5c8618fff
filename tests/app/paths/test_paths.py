"""POST /v1/paths: a verified leg as GeoJSON, and each way a request can be refused."""

from __future__ import annotations

import threading
import time
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.errors import CATALOGUE
from app.planning import FAILURE_CODES
from core import FailureReason
from tests.app.helpers import (
    assert_problem,
    box,
    city_with_buildings,
    collection,
    grid_city,
    lonlat,
    min_clearance_m,
    new_city,
    to_local,
)


@pytest.fixture
def city(client: TestClient) -> dict[str, Any]:
    document = grid_city(count=3, spacing_m=100, height=40)
    city_id = city_with_buildings(client, document)
    vehicle_id = client.post("/v1/vehicles", json={"name": "d"}).json()["id"]
    return {"city_id": city_id, "vehicle_id": vehicle_id, "document": document}


def _request(city: dict[str, Any], **changes: Any) -> dict[str, Any]:
    body = {
        "city_id": city["city_id"],
        "vehicle_id": city["vehicle_id"],
        "start": lonlat(-160, -160),
        "goal": lonlat(160, 150),
        "payload_kg": 2.0,
    }
    body.update(changes)
    return {key: value for key, value in body.items() if value is not None}


def test_path_is_a_verified_line_string(client: TestClient, city: dict[str, Any]) -> None:
    response = client.post("/v1/paths", json=_request(city))
    assert response.status_code == 200, response.text
    assert response.headers["content-type"].startswith("application/geo+json")
    feature = response.json()
    assert feature["type"] == "Feature" and feature["altitude_reference"] == "AGL"
    coordinates = feature["geometry"]["coordinates"]
    assert feature["geometry"]["type"] == "LineString"
    assert all(len(position) == 3 for position in coordinates)
    local = to_local(coordinates)
    steps = np.linalg.norm(np.diff(local, axis=0), axis=1)
    assert steps.max() <= 2.0 + 1e-3
    assert coordinates[0][2] == 0.0 and coordinates[-1][2] == 0.0
    np.testing.assert_allclose(local[0, :2], to_local([[*lonlat(-160, -160), 0]])[0, :2], atol=0.01)
    properties = feature["properties"]
    assert properties["city_version"] == 1
    assert properties["length_m"] == pytest.approx(steps.sum(), rel=0.01)
    assert properties["energy_wh"] > 0 and properties["duration_s"] > 0
    assert isinstance(properties["decisions"], list)
    actions = {"direct", "fly_around", "fly_over", "fly_over_refused"}
    assert all(decision["action"] in actions for decision in properties["decisions"])
    assert min_clearance_m(coordinates, city["document"]) >= 5.0 - 0.01


def test_start_in_the_air_and_inline_vehicle(client: TestClient, city: dict[str, Any]) -> None:
    body = _request(
        city, vehicle_id=None, vehicle={"battery_wh": 800}, start=[*lonlat(-160, -160), 30.0]
    )
    response = client.post("/v1/paths", json=body)
    assert response.status_code == 200, response.text
    assert response.json()["geometry"]["coordinates"][0][2] == pytest.approx(30.0)


def test_start_and_goal_inside_buildings(client: TestClient, city: dict[str, Any]) -> None:
    inside = lonlat(0, 0)
    body = assert_problem(
        client.post("/v1/paths", json=_request(city, start=inside)), 422, "start_in_safety_zone"
    )
    assert body["errors"][0]["id"] == "b11"
    assert_problem(
        client.post("/v1/paths", json=_request(city, goal=lonlat(-100, 17))),
        422,
        "goal_in_safety_zone",
    )


def _yard(name: str) -> list[dict[str, Any]]:
    """Four 40 m walls round a 30 m x 30 m yard at the city centre: a vertical take-off
    vehicle climbs out of it, a fixed-wing one (turning radius 10 m) has no room."""
    half, wall = 15.0, 10.0
    walls = [
        (-half - wall, half, 2 * (half + wall), wall),
        (-half - wall, -half - wall, 2 * (half + wall), wall),
        (-half - wall, -half, wall, 2 * half),
        (half, -half, wall, 2 * half),
    ]
    return [
        {
            "type": "Feature",
            "id": f"{name}-{i}",
            "geometry": {"type": "Polygon", "coordinates": box(x, y, width, depth)},
            "properties": {"height": 40.0},
        }
        for i, (x, y, width, depth) in enumerate(walls)
    ]


@pytest.mark.parametrize(
    ("start_x", "goal_x", "code"),
    [(0.0, 600.0, "no_room_to_climb_out"), (600.0, 0.0, "no_room_to_glide_in")],
)
def test_a_fixed_wing_vehicle_is_told_which_end_has_no_room(
    client: TestClient, start_x: float, goal_x: float, code: str
) -> None:
    marker = {  # a low shed 700 m east: the coverage then reaches the far end
        "type": "Feature",
        "id": "shed",
        "geometry": {"type": "Polygon", "coordinates": box(700.0, 40.0, 10.0, 10.0)},
        "properties": {"height": 4.0},
    }
    city_id = city_with_buildings(client, collection(*_yard("yard"), marker))
    wing = client.post("/v1/vehicles", json={"name": "wing", "vertical_takeoff": False})
    body = {
        "city_id": city_id,
        "vehicle_id": wing.json()["id"],
        "start": lonlat(start_x, 0.0),
        "goal": lonlat(goal_x, 0.0),
    }
    problem = assert_problem(client.post("/v1/paths", json=body), 422, code)
    assert problem["errors"][0]["reason"] == code
    assert problem["errors"][0]["id"].startswith("yard-")
    drone = client.post("/v1/vehicles", json={"name": "drone"}).json()["id"]
    assert client.post("/v1/paths", json={**body, "vehicle_id": drone}).status_code == 200


def test_above_the_ceiling(client: TestClient, city: dict[str, Any]) -> None:
    body = _request(city, start=[*lonlat(-160, -160), 500.0])
    assert_problem(client.post("/v1/paths", json=body), 422, "above_max_altitude")


@pytest.mark.parametrize(
    "changes",
    [
        {"vehicle": {"battery_wh": 100}},
        {"vehicle_id": None},
        {"start": [200.0, 0.0]},
        {"start": [0.0, 95.0]},
        {"start": [24.9]},
        {"start": [24.9, 60.1, -5.0]},
        {"start": [24.9, 60.1, 1.0, 2.0]},
        {"start": "here"},
        {"payload_kg": -1},
        {"payload_kg": 1e6},
        {"options": {"safety_distance_m": 0}},
        {"options": {"cruise_altitude_m": 100, "max_altitude_m": 50}},
        {"options": {"unknown": 1}},
    ],
)
def test_invalid_requests(
    client: TestClient, city: dict[str, Any], changes: dict[str, Any]
) -> None:
    body = _request(city)
    body.update(changes)
    body = {key: value for key, value in body.items() if value is not None}
    assert_problem(client.post("/v1/paths", json=body), 422, "validation_error")


def test_nan_position(client: TestClient, city: dict[str, Any]) -> None:
    raw = (
        f'{{"city_id": "{city["city_id"]}", "vehicle_id": "{city["vehicle_id"]}", '
        '"start": [NaN, 60.1], "goal": [24.9, 60.1]}'
    ).encode()
    response = client.post("/v1/paths", content=raw, headers={"content-type": "application/json"})
    assert_problem(response, 422, "validation_error")


def test_payload_over_capacity(client: TestClient, city: dict[str, Any]) -> None:
    assert_problem(
        client.post("/v1/paths", json=_request(city, payload_kg=6)), 422, "payload_exceeds_capacity"
    )


def test_far_outside_the_city(client: TestClient, city: dict[str, Any]) -> None:
    assert_problem(
        client.post("/v1/paths", json=_request(city, goal=[30.0, 60.1])), 422, "outside_city"
    )


def test_unknown_ids(client: TestClient, city: dict[str, Any]) -> None:
    assert_problem(
        client.post("/v1/paths", json=_request(city, city_id="nope")), 404, "city_not_found"
    )
    assert_problem(
        client.post("/v1/paths", json=_request(city, vehicle_id="nope")), 404, "vehicle_not_found"
    )


def test_city_never_uploaded_has_no_paths(client: TestClient, city: dict[str, Any]) -> None:
    for center in (None, [24.9384, 60.1699]):
        empty = new_city(client, center)
        assert_problem(
            client.post("/v1/paths", json=_request(city, city_id=empty)), 409, "no_buildings"
        )


def test_metrics_count_outcomes(client: TestClient, city: dict[str, Any]) -> None:
    client.post("/v1/paths", json=_request(city))
    client.post("/v1/paths", json=_request(city, start=lonlat(0, 0)))
    text = client.get("/metrics").text
    assert 'planner_paths_total{outcome="ok"} 1.0' in text
    assert 'planner_paths_total{outcome="start_in_safety_zone"} 1.0' in text
    assert 'planner_planning_duration_seconds_count{kind="path"} 2.0' in text
    assert (
        'planner_http_request_duration_seconds_count{method="POST",route="/v1/paths",'
        'status="200"} 1.0'
    ) in text


def test_index_still_building_answers_503(
    make_client: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    from app.cities.buildings import BuildingService

    client = make_client(index_wait_s=0.05, warm_index_on_upload=False)
    release = threading.Event()
    original = BuildingService._model

    def slow_model(self: BuildingService, *args: Any) -> Any:
        release.wait(10)
        return original(self, *args)

    monkeypatch.setattr(BuildingService, "_model", slow_model)
    city = {
        "city_id": city_with_buildings(client),
        "vehicle_id": client.post("/v1/vehicles", json={}).json()["id"],
    }
    refused = client.post("/v1/paths", json=_request(city))
    assert_problem(refused, 503, "city_index_building")
    assert refused.headers["retry-after"] == "5"
    release.set()
    for _ in range(100):
        response = client.post("/v1/paths", json=_request(city))
        if response.status_code == 200:
            break
        time.sleep(0.05)
    assert response.status_code == 200, response.text


def test_every_failure_reason_has_a_catalogued_code() -> None:
    assert set(FAILURE_CODES) == set(FailureReason)
    assert set(FAILURE_CODES.values()) <= set(CATALOGUE)
