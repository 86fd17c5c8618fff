"""Vehicle profiles: defaults, round trip, pagination, and absurd values refused."""

from __future__ import annotations

from typing import Any

import pytest
from fastapi.testclient import TestClient

from core.model import Vehicle
from tests.app.helpers import assert_problem


def test_defaults_are_the_cores(client: TestClient) -> None:
    response = client.post("/v1/vehicles", json={"name": "drone"})
    assert response.status_code == 201
    body = response.json()
    defaults = Vehicle()
    for field in (
        "empty_mass_kg",
        "battery_mass_kg",
        "max_payload_kg",
        "battery_wh",
        "cruise_speed_mps",
        "lift_to_drag",
        "efficiency",
        "min_turn_radius_m",
        "min_vertical_radius_m",
        "max_climb_deg",
        "max_descent_deg",
        "descent_recovery",
        "vertical_takeoff",
    ):
        assert body[field] == getattr(defaults, field), field
    assert client.get(f"/v1/vehicles/{body['id']}").json() == body


def test_list_paginated(client: TestClient) -> None:
    ids = [
        client.post("/v1/vehicles", json={"battery_wh": 1000 + i}).json()["id"] for i in range(3)
    ]
    first = client.get("/v1/vehicles", params={"limit": 2}).json()
    second = client.get("/v1/vehicles", params={"cursor": first["next_cursor"]}).json()
    assert [v["id"] for v in first["items"] + second["items"]] == ids
    assert second["next_cursor"] is None


@pytest.mark.parametrize(
    "fields",
    [
        {"empty_mass_kg": -1},
        {"empty_mass_kg": 0},
        {"empty_mass_kg": 10_000},
        {"battery_mass_kg": 1e9},
        {"max_payload_kg": -0.1},
        {"max_payload_kg": 5000},
        {"battery_wh": 0},
        {"cruise_speed_mps": 1000},
        {"efficiency": 1.5},
        {"max_climb_deg": 90},
        {"descent_recovery": 2},
        {"vertical_takeoff": "yes"},
        {"lift_to_drag": "three"},
        {"unknown_field": 1},
    ],
)
def test_bad_profiles(client: TestClient, fields: dict[str, Any]) -> None:
    assert_problem(client.post("/v1/vehicles", json=fields), 422, "validation_error")
    assert client.get("/v1/vehicles").json()["items"] == []


def test_nan_and_infinity_refused(client: TestClient) -> None:
    for raw in (b'{"battery_wh": NaN}', b'{"battery_wh": Infinity}', b'{"battery_wh": 1e999}'):
        response = client.post(
            "/v1/vehicles", content=raw, headers={"content-type": "application/json"}
        )
        assert 400 <= response.status_code < 500
        assert response.headers["content-type"].startswith("application/problem+json")
    assert client.get("/v1/vehicles").json()["items"] == []


def test_unknown_vehicle(client: TestClient) -> None:
    assert_problem(client.get("/v1/vehicles/none"), 404, "vehicle_not_found")
