"""Keys, roles and tenants: 401/403 per RFC 6750, key management, tenant isolation."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient
from pydantic import SecretStr

from tests.app.conftest import bearer
from tests.app.helpers import assert_problem, city_with_buildings, grid_city, lonlat, new_city

Keys = dict[str, dict[str, str]]

PROTECTED = [
    ("GET", "/v1/cities"),
    ("POST", "/v1/cities"),
    ("GET", "/v1/cities/x"),
    ("DELETE", "/v1/cities/x"),
    ("PUT", "/v1/cities/x/buildings"),
    ("GET", "/v1/cities/x/buildings"),
    ("PUT", "/v1/cities/x/charging-stations"),
    ("GET", "/v1/cities/x/charging-stations"),
    ("POST", "/v1/vehicles"),
    ("GET", "/v1/vehicles"),
    ("GET", "/v1/vehicles/x"),
    ("POST", "/v1/paths"),
    ("POST", "/v1/plans"),
    ("GET", "/v1/plans/x"),
    ("GET", "/v1/plans/x/route"),
    ("POST", "/v1/keys"),
    ("GET", "/v1/keys"),
    ("DELETE", "/v1/keys/x"),
]


@pytest.mark.parametrize(("method", "path"), PROTECTED)
def test_every_endpoint_needs_a_key(client: TestClient, method: str, path: str) -> None:
    response = client.request(method, path, headers={"Authorization": ""})
    # an empty header is "a key was given but is bad"
    assert_problem(response, 401, "invalid_token")
    del client.headers["Authorization"]
    response = client.request(method, path, json={})
    body = assert_problem(response, 401, "unauthenticated")
    assert response.headers["WWW-Authenticate"].startswith("Bearer")
    assert "error=" not in response.headers["WWW-Authenticate"]
    assert "detail" not in body or "uavp_" not in body["detail"]


@pytest.mark.parametrize(
    "header", ["Bearer uavp_not-a-key", "Basic dXNlcjpwYXNz", "Bearer", "bearer  " + "x" * 500]
)
def test_bad_keys_are_invalid_token(client: TestClient, header: str) -> None:
    response = client.get("/v1/cities", headers={"Authorization": header})
    assert_problem(response, 401, "invalid_token")
    assert 'error="invalid_token"' in response.headers["WWW-Authenticate"]


def test_open_endpoints(client: TestClient) -> None:
    del client.headers["Authorization"]
    assert client.get("/healthz").status_code == 200
    assert client.get("/readyz").status_code == 200
    assert client.get("/metrics").status_code == 200


def test_metrics_can_require_a_key(make_client: object) -> None:
    protected = make_client(metrics_require_key=True)  # type: ignore[operator]
    key = protected.headers["Authorization"]
    del protected.headers["Authorization"]
    assert_problem(protected.get("/metrics"), 401, "unauthenticated")
    assert protected.get("/metrics", headers={"Authorization": key}).status_code == 200


def test_roles(client: TestClient, api_keys: Keys) -> None:
    operator = bearer(api_keys["default"]["operator"])
    dispatcher = bearer(api_keys["default"]["dispatcher"])
    city = client.post("/v1/cities", json={"name": "c"}, headers=operator)
    assert city.status_code == 201
    city_id = city.json()["id"]
    assert (
        client.put(
            f"/v1/cities/{city_id}/buildings", json=grid_city(), headers=operator
        ).status_code
        == 200
    )
    response = client.post("/v1/cities", json={"name": "c"}, headers=dispatcher)
    assert_problem(response, 403, "forbidden")
    assert 'error="insufficient_scope"' in response.headers["WWW-Authenticate"]
    assert_problem(
        client.put(f"/v1/cities/{city_id}/buildings", json=grid_city(), headers=dispatcher),
        403,
        "forbidden",
    )
    assert_problem(client.post("/v1/vehicles", json={}, headers=dispatcher), 403, "forbidden")
    vehicle_id = client.post("/v1/vehicles", json={}, headers=operator).json()["id"]
    assert client.get(f"/v1/cities/{city_id}", headers=dispatcher).status_code == 200
    assert client.get(f"/v1/vehicles/{vehicle_id}", headers=dispatcher).status_code == 200
    path = {
        "city_id": city_id,
        "vehicle_id": vehicle_id,
        "start": lonlat(-150, -150),
        "goal": lonlat(150, 150),
    }
    assert client.post("/v1/paths", json=path, headers=dispatcher).status_code == 200
    assert_problem(client.post("/v1/paths", json=path, headers=operator), 403, "forbidden")
    assert_problem(client.get("/v1/keys", headers=operator), 403, "forbidden")
    assert_problem(client.get("/v1/keys", headers=dispatcher), 403, "forbidden")


def test_key_lifecycle(client: TestClient, api_keys: Keys) -> None:
    client.headers["Authorization"] = f"Bearer {api_keys['platform']['admin']}"
    created = client.post("/v1/keys", json={"role": "dispatcher", "tenant": "acme", "name": "d1"})
    assert created.status_code == 201, created.text
    body = created.json()
    key = body["key"]
    assert key.startswith(body["prefix"]) and body["tenant"] == "acme"
    assert client.get("/v1/cities", headers=bearer(key)).status_code == 200
    listed = client.get("/v1/keys", params={"tenant": "acme"}).json()["items"]
    assert [item["id"] for item in listed] == [body["id"]]
    assert "key" not in listed[0] and key not in client.get("/v1/keys").text
    assert client.delete(f"/v1/keys/{body['id']}").status_code == 204
    assert client.delete(f"/v1/keys/{body['id']}").status_code == 204
    assert_problem(client.get("/v1/cities", headers=bearer(key)), 401, "invalid_token")
    revoked = client.get("/v1/keys", params={"tenant": "acme"}).json()["items"][0]
    assert revoked["revoked_at"] is not None
    assert_problem(client.delete("/v1/keys/nope"), 404, "key_not_found")
    assert client.post("/v1/keys", json={"role": "root", "tenant": "acme"}).status_code == 422
    assert client.post("/v1/keys", json={"role": "admin", "tenant": "Bad Name"}).status_code == 422


def test_other_tenants_resources_are_missing(client: TestClient, api_keys: Keys) -> None:
    city_id = city_with_buildings(client)
    empty_city = new_city(client)
    vehicle_id = client.post("/v1/vehicles", json={}).json()["id"]
    plan = client.post(
        "/v1/plans",
        json={
            "city_id": city_id,
            "vehicle_id": vehicle_id,
            "depot": lonlat(-150, -150),
            "deliveries": [{"id": "a", "location": lonlat(150, 150), "payload_kg": 1}],
        },
    )
    assert plan.status_code == 201, plan.text
    plan_id = plan.json()["id"]
    other = bearer(api_keys["other"]["admin"])
    for path, code in [
        (f"/v1/cities/{city_id}", "city_not_found"),
        (f"/v1/cities/{city_id}/buildings", "city_not_found"),
        (f"/v1/cities/{city_id}/charging-stations", "city_not_found"),
        (f"/v1/vehicles/{vehicle_id}", "vehicle_not_found"),
        (f"/v1/plans/{plan_id}", "plan_not_found"),
        (f"/v1/plans/{plan_id}/route", "plan_not_found"),
    ]:
        theirs = client.get(path, headers=other)
        missing = client.get(
            path.replace(city_id, "0" * 32).replace(vehicle_id, "0" * 32).replace(plan_id, "0" * 32)
        )
        body = assert_problem(theirs, 404, code)
        assert set(body) == set(missing.json()) and missing.status_code == 404
    assert client.get("/v1/cities", headers=other).json()["items"] == []
    assert client.get("/v1/vehicles", headers=other).json()["items"] == []
    assert_problem(client.delete(f"/v1/cities/{empty_city}", headers=other), 404, "city_not_found")
    assert_problem(
        client.put(f"/v1/cities/{city_id}/buildings", json=grid_city(), headers=other),
        404,
        "city_not_found",
    )
    job = {
        "city_id": city_id,
        "vehicle_id": vehicle_id,
        "depot": lonlat(-150, -150),
        "deliveries": [{"id": "a", "location": lonlat(150, 150), "payload_kg": 1}],
    }
    assert_problem(client.post("/v1/plans", json=job, headers=other), 404, "city_not_found")
    mine = client.post("/v1/vehicles", json={}, headers=other).json()["id"]
    assert_problem(
        client.post("/v1/plans", json={**job, "vehicle_id": mine}, headers=other),
        404,
        "city_not_found",
    )
    assert client.get(f"/v1/cities/{empty_city}").status_code == 200


def test_admin_key_from_settings(make_client: object) -> None:
    secret = "settings-admin-key-0123456789"
    test_client = make_client(admin_api_key=SecretStr(secret))  # type: ignore[operator]
    response = test_client.get("/v1/keys", headers=bearer(secret))
    assert response.status_code == 200
    assert any(item["name"] == "PLANNER_ADMIN_API_KEY" for item in response.json()["items"])
    assert secret not in response.text
