"""City lifecycle over HTTP: create, read, list with pagination, delete."""

from __future__ import annotations

from fastapi.testclient import TestClient

from tests.app.helpers import CENTER, assert_problem, city_with_buildings, new_city


def test_create_and_get(client: TestClient) -> None:
    response = client.post("/v1/cities", json={"name": "Helsinki", "center": list(CENTER)})
    assert response.status_code == 201
    city = response.json()
    assert city["name"] == "Helsinki"
    assert city["center"] == list(CENTER)
    assert city["center_source"] == "given"
    assert city["building_version"] == 0
    assert client.get(f"/v1/cities/{city['id']}").json() == city


def test_center_fixed_by_first_upload(client: TestClient) -> None:
    city_id = new_city(client)
    assert client.get(f"/v1/cities/{city_id}").json()["center"] is None
    from tests.app.helpers import grid_city

    client.put(f"/v1/cities/{city_id}/buildings", json=grid_city())
    first = client.get(f"/v1/cities/{city_id}").json()
    assert first["center_source"] == "first_upload"
    assert abs(first["center"][0] - CENTER[0]) < 1e-4
    client.put(f"/v1/cities/{city_id}/buildings", json=grid_city(count=2, spacing_m=400))
    assert client.get(f"/v1/cities/{city_id}").json()["center"] == first["center"]


def test_list_is_paginated_oldest_first(client: TestClient) -> None:
    ids = [new_city(client) for _ in range(5)]
    seen: list[str] = []
    cursor = None
    while True:
        params: dict[str, str | int] = {"limit": 2}
        if cursor:
            params["cursor"] = cursor
        page = client.get("/v1/cities", params=params).json()
        seen += [city["id"] for city in page["items"]]
        cursor = page["next_cursor"]
        if cursor is None:
            break
    assert seen == ids


def test_page_size_limits(client: TestClient) -> None:
    assert_problem(client.get("/v1/cities", params={"limit": 0}), 422, "validation_error")
    assert_problem(client.get("/v1/cities", params={"limit": 100000}), 422, "validation_error")
    assert_problem(client.get("/v1/cities", params={"cursor": "'; drop"}), 422, "invalid_cursor")


def test_delete_removes_city_and_buildings(client: TestClient) -> None:
    city_id = city_with_buildings(client)
    assert client.delete(f"/v1/cities/{city_id}").status_code == 204
    assert_problem(client.get(f"/v1/cities/{city_id}"), 404, "city_not_found")
    assert_problem(client.get(f"/v1/cities/{city_id}/buildings"), 404, "city_not_found")
    assert_problem(client.delete(f"/v1/cities/{city_id}"), 404, "city_not_found")


def test_unknown_city(client: TestClient) -> None:
    assert_problem(client.get("/v1/cities/nope"), 404, "city_not_found")


def test_bad_create_bodies(client: TestClient) -> None:
    assert_problem(
        client.post(
            "/v1/cities", content=b"{not json", headers={"content-type": "application/json"}
        ),
        400,
        "malformed_json",
    )
    assert_problem(client.post("/v1/cities", json={}), 422, "validation_error")
    assert_problem(client.post("/v1/cities", json={"name": ""}), 422, "validation_error")
    assert_problem(
        client.post("/v1/cities", json={"name": "x", "center": [200, 0]}), 422, "validation_error"
    )
    assert_problem(
        client.post("/v1/cities", json={"name": "x", "center": [0, -91]}), 422, "validation_error"
    )
    assert_problem(
        client.post(
            "/v1/cities",
            content=b'{"name": "x", "center": [NaN, 0]}',
            headers={"content-type": "application/json"},
        ),
        422,
        "validation_error",
    )
    assert_problem(client.post("/v1/cities", json=["name"]), 422, "validation_error")
    assert client.get("/v1/cities").json()["items"] == []


def test_unknown_route_is_problem(client: TestClient) -> None:
    assert_problem(client.get("/v1/nothing"), 404, "not_found")
    assert_problem(client.patch("/v1/cities"), 405, "method_not_allowed")


def test_deeply_nested_json(client: TestClient) -> None:
    deep = b"[" * 100_000 + b"]" * 100_000
    for method, url in (("POST", "/v1/cities"), ("PUT", "/v1/cities/x/buildings")):
        response = client.request(
            method, url, content=deep, headers={"content-type": "application/json"}
        )
        assert_problem(response, 400, "malformed_json")
