"""Limits from settings: bodies (413, by Content-Length and while streaming), buildings,
vertices, stations, deliveries (422 with their own codes), safety distances and time budget."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator

from fastapi.testclient import TestClient

from tests.app.helpers import assert_problem, city_with_buildings, collection, grid_city, lonlat

MakeClient = Callable[..., TestClient]


def _job(city_id: str, vehicle_id: str, **options: object) -> dict[str, object]:
    return {
        "city_id": city_id,
        "vehicle_id": vehicle_id,
        "depot": lonlat(-150, -150),
        "deliveries": [{"id": "a", "location": lonlat(150, 150), "payload_kg": 1}],
        "options": options,
    }


def test_request_body_limit_by_content_length(make_client: MakeClient) -> None:
    client = make_client(max_request_bytes=200)
    response = client.post("/v1/cities", json={"name": "x" * 300})
    body = assert_problem(response, 413, "payload_too_large")
    assert "200 bytes" in body["detail"]
    assert client.get("/v1/cities").json()["items"] == []
    assert client.post("/v1/cities", json={"name": "small"}).status_code == 201


def test_upload_limit_is_separate_and_checked_while_streaming(make_client: MakeClient) -> None:
    client = make_client(max_request_bytes=100, max_upload_bytes=50_000)
    city_id = client.post("/v1/cities", json={"name": "c"}).json()["id"]
    assert client.put(f"/v1/cities/{city_id}/buildings", json=grid_city(2)).status_code == 200

    def chunks() -> Iterator[bytes]:
        yield b'{"type": "FeatureCollection", "features": ['
        for _ in range(100):
            yield b" " * 1000

    response = client.put(
        f"/v1/cities/{city_id}/buildings",
        content=chunks(),
        headers={"Content-Type": "application/geo+json"},
    )
    assert_problem(response, 413, "payload_too_large")
    assert client.get(f"/v1/cities/{city_id}").json()["building_version"] == 1


def test_buildings_per_city(make_client: MakeClient) -> None:
    client = make_client(max_buildings_per_city=4)
    city_id = client.post("/v1/cities", json={"name": "c"}).json()["id"]
    response = client.put(f"/v1/cities/{city_id}/buildings", json=grid_city(3))
    assert_problem(response, 422, "too_many_buildings")
    assert client.get(f"/v1/cities/{city_id}").json()["building_version"] == 0


def test_vertices_per_building(make_client: MakeClient) -> None:
    client = make_client(max_vertices_per_building=4)
    city_id = client.post("/v1/cities", json={"name": "c"}).json()["id"]
    response = client.put(f"/v1/cities/{city_id}/buildings", json=grid_city(2))
    body = assert_problem(response, 422, "too_many_vertices")
    assert [item["index"] for item in body["errors"]] == [0, 1, 2, 3]
    assert client.get(f"/v1/cities/{city_id}").json()["building_version"] == 0


def test_stations_per_city(make_client: MakeClient) -> None:
    client = make_client(max_stations_per_city=1)
    city_id = client.post("/v1/cities", json={"name": "c"}).json()["id"]
    stations = collection(
        *[
            {"type": "Feature", "id": f"s{i}", "geometry": {"type": "Point", "coordinates": p}}
            for i, p in enumerate([lonlat(0, 0), lonlat(50, 0)])
        ]
    )
    response = client.put(f"/v1/cities/{city_id}/charging-stations", json=stations)
    assert_problem(response, 422, "too_many_stations")


def test_deliveries_per_plan(make_client: MakeClient) -> None:
    client = make_client(max_deliveries_per_plan=1)
    city_id = city_with_buildings(client)
    vehicle_id = client.post("/v1/vehicles", json={}).json()["id"]
    job = _job(city_id, vehicle_id)
    job["deliveries"] = [
        {"id": str(i), "location": lonlat(150, 150), "payload_kg": 1} for i in range(2)
    ]
    assert_problem(client.post("/v1/plans", json=job), 422, "too_many_deliveries")


def test_safety_distance_must_be_configured(make_client: MakeClient) -> None:
    client = make_client(safety_distances_m=[5.0, 10.0])
    city_id = city_with_buildings(client)
    vehicle_id = client.post("/v1/vehicles", json={}).json()["id"]
    body = assert_problem(
        client.post("/v1/plans", json=_job(city_id, vehicle_id, safety_distance_m=7.5)),
        422,
        "unsupported_safety_distance",
    )
    assert "5, 10" in body["detail"]
    path = {
        "city_id": city_id,
        "vehicle_id": vehicle_id,
        "start": lonlat(-150, -150),
        "goal": lonlat(150, 150),
        "options": {"safety_distance_m": 7.5},
    }
    assert_problem(client.post("/v1/paths", json=path), 422, "unsupported_safety_distance")
    path["options"] = {"safety_distance_m": 10.0}
    assert client.post("/v1/paths", json=path).status_code == 200


def test_time_budget_gives_planning_timeout_never_a_partial_route(
    make_client: MakeClient,
) -> None:
    client = make_client(planning_time_budget_s=0.01)
    city_id = city_with_buildings(client)
    vehicle_id = client.post("/v1/vehicles", json={}).json()["id"]
    response = client.post("/v1/plans", json=_job(city_id, vehicle_id))
    assert_problem(response, 422, "planning_timeout")
    path = {
        "city_id": city_id,
        "vehicle_id": vehicle_id,
        "start": lonlat(-150, -150),
        "goal": lonlat(150, 150),
    }
    assert_problem(client.post("/v1/paths", json=path), 422, "planning_timeout")


def test_limits_are_in_the_openapi_descriptions(client: TestClient) -> None:
    document = client.get("/openapi.json").text
    for name in (
        "PLANNER_MAX_UPLOAD_BYTES",
        "PLANNER_MAX_REQUEST_BYTES",
        "PLANNER_MAX_BUILDINGS_PER_CITY",
        "PLANNER_MAX_VERTICES_PER_BUILDING",
        "PLANNER_MAX_STATIONS_PER_CITY",
        "PLANNER_MAX_DELIVERIES_PER_PLAN",
        "PLANNER_PLANNING_TIME_BUDGET_S",
        "PLANNER_SAFETY_DISTANCES_M",
    ):
        assert name in document, name


def test_nul_characters_are_refused_everywhere(client: TestClient) -> None:
    city_id = client.post("/v1/cities", json={"name": "c"}).json()["id"]
    assert_problem(client.post("/v1/cities", json={"name": "a\x00b"}), 422, "invalid_characters")
    assert_problem(client.get("/v1/cities/a%00b"), 422, "invalid_characters")
    assert_problem(client.get("/v1/cities", params={"cursor": "a\x00"}), 422, "invalid_characters")
    upload = collection(
        {
            "type": "Feature",
            "id": "x\x00",
            "geometry": {"type": "Point", "coordinates": lonlat(0, 0)},
        }
    )
    response = client.put(f"/v1/cities/{city_id}/charging-stations", json=upload)
    assert_problem(response, 422, "invalid_characters")
    escaped = client.post("/v1/cities", json={"name": "a\\u0000b"})
    assert escaped.status_code == 201 and escaped.json()["name"] == "a\\u0000b"
    assert_problem(
        client.get("/v1/cities/x", headers={"Authorization": "Bearer a\tb"}), 401, "invalid_token"
    )


def test_planning_slots_queue_then_answer_busy(make_client: MakeClient) -> None:
    """With the one slot held, a request waits (at most PLANNER_PLANNING_QUEUE_WAIT_S, and
    never more than half its budget), then answers 503 with the time by which the holder
    will have let go."""
    client = make_client(planning_concurrency=1, planning_queue_wait_s=0.2)
    city_id = city_with_buildings(client)
    vehicle_id = client.post("/v1/vehicles", json={}).json()["id"]
    path = {
        "city_id": city_id,
        "vehicle_id": vehicle_id,
        "start": lonlat(-150, -150),
        "goal": lonlat(150, 150),
    }
    gate = client.app.state.resources.planning_gate  # type: ignore[attr-defined]
    now = time.monotonic()
    with gate.slot("someone", now + 1.0, now + 2.5):
        response = client.post("/v1/paths", json=path)
        assert_problem(response, 503, "planner_busy")
        assert response.headers["Retry-After"] in ("2", "3")
        assert_problem(
            client.post("/v1/plans", json=_job(city_id, vehicle_id)), 503, "planner_busy"
        )
    assert client.post("/v1/paths", json=path).status_code == 200
