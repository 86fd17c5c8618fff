"""Issue 10.7: each of these answered 500; each is now a typed answer. A bug the service cannot
turn into one (the planner's own path failing its verifier) stays a visible 500 with the
request id, logged."""

from __future__ import annotations

import dataclasses
import logging
import math
from typing import Any

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import delete

import app.plans.render as plan_render
import app.plans.service as plan_service
from app.cities.models import City
from core import UnsafePathError
from tests.app.helpers import assert_problem, city_with_buildings, lonlat, new_city


@pytest.fixture
def city_id(client: TestClient) -> str:
    return city_with_buildings(client)


def _path(client: TestClient, city_id: str) -> dict[str, Any]:
    vehicle_id = client.post("/v1/vehicles", json={}).json()["id"]
    return {
        "city_id": city_id,
        "vehicle_id": vehicle_id,
        "start": lonlat(-150, -150),
        "goal": lonlat(150, 150),
    }


def _job(client: TestClient, city_id: str) -> dict[str, Any]:
    vehicle_id = client.post("/v1/vehicles", json={}).json()["id"]
    return {
        "city_id": city_id,
        "vehicle_id": vehicle_id,
        "depot": lonlat(-150, -150),
        "deliveries": [{"id": "a", "location": lonlat(150, 150), "payload_kg": 1}],
    }


@pytest.mark.parametrize(
    "cursor", ["1i99999999999999999999", "99999999999999999999i1", "1i2147483648"]
)
def test_huge_building_cursors_are_invalid_cursor(
    client: TestClient, city_id: str, cursor: str
) -> None:
    response = client.get(f"/v1/cities/{city_id}/buildings", params={"cursor": cursor})
    assert_problem(response, 422, "invalid_cursor")


def test_huge_station_cursors_are_invalid_cursor(client: TestClient) -> None:
    city = new_city(client)
    for cursor in ("99999999999999999999", "2147483648", "1e9"):
        response = client.get(f"/v1/cities/{city}/charging-stations", params={"cursor": cursor})
        assert_problem(response, 422, "invalid_cursor")
    assert client.get(f"/v1/cities/{city}/charging-stations", params={"cursor": "5"}).is_success


def test_idempotency_keys_past_255_characters_are_refused(client: TestClient, city_id: str) -> None:
    job = _job(client, city_id)
    for key in ("k" * 256, "k" * 257, '"' + "k" * 256 + '"', "", '""', "   ", b"caf\xc3\xa9"):
        response = client.post("/v1/plans", json=job, headers={"Idempotency-Key": key})
        assert_problem(response, 422, "invalid_idempotency_key")
    longest = '"' + "k" * 255 + '"'
    first = client.post("/v1/plans", json=job, headers={"Idempotency-Key": longest})
    assert first.status_code == 201, first.text
    again = client.post("/v1/plans", json=job, headers={"Idempotency-Key": "k" * 255})
    assert again.json()["id"] == first.json()["id"]


@pytest.mark.parametrize("escape", ["\\ud800", "\\udfff", "x\\udc00y", "\\ud83d"])
def test_lone_surrogates_in_uploads_are_invalid_characters(client: TestClient, escape: str) -> None:
    city = city_with_buildings(client)
    point = lonlat(50, 50)  # in a street of the grid, in its coverage
    stations = (
        '{"type": "FeatureCollection", "features": [{"type": "Feature", "id": "s1", '
        f'"properties": {{"name": "{escape}"}}, '
        f'"geometry": {{"type": "Point", "coordinates": [{point[0]}, {point[1]}]}}}}]}}'
    )
    headers = {"Content-Type": "application/geo+json"}
    response = client.put(f"/v1/cities/{city}/charging-stations", content=stations, headers=headers)
    assert_problem(response, 422, "invalid_characters")
    buildings = stations.replace('"id": "s1"', f'"id": "{escape}"')
    response = client.put(f"/v1/cities/{city}/buildings", content=buildings, headers=headers)
    assert_problem(response, 422, "invalid_characters")
    paired = stations.replace(escape, "\\ud83d\\ude00")
    response = client.put(f"/v1/cities/{city}/charging-stations", content=paired, headers=headers)
    assert response.status_code == 200, response.text
    listed = client.get(f"/v1/cities/{city}/charging-stations").json()["features"]
    assert listed[0]["properties"]["name"] == "\U0001f600"


def test_an_infinite_energy_is_non_finite_result(
    client: TestClient, city_id: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The ranges keep every energy finite; should a computation still overflow, the answer is
    typed (JSON cannot carry infinity: it used to fail rendering with a 500)."""
    resources = client.app.state.resources  # type: ignore[attr-defined]
    real_leg = resources.leg_planner

    def overflowing_leg(*args: Any, **kwargs: Any) -> Any:
        return dataclasses.replace(real_leg(*args, **kwargs), energy_wh=math.inf)

    monkeypatch.setattr(resources, "leg_planner", overflowing_leg)
    path = _path(client, city_id)
    assert_problem(client.post("/v1/paths", json=path), 422, "non_finite_result")
    monkeypatch.setattr(resources, "leg_planner", real_leg)  # plans fly real legs
    real_render = plan_render.render

    def overflowing_render(*args: Any) -> plan_render.RenderedPlan:
        rendered = real_render(*args)
        summary = {**rendered.summary, "total_energy_wh": math.inf}
        return dataclasses.replace(rendered, summary=summary)

    monkeypatch.setattr(plan_render, "render", overflowing_render)
    job = _job(client, city_id)
    response = client.post("/v1/plans", json=job, headers={"Idempotency-Key": "inf"})
    assert_problem(response, 422, "non_finite_result")


def test_deleting_the_city_while_its_plan_runs_is_city_not_found(
    client: TestClient, city_id: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The race of the issue, made deterministic: the city is deleted (by another session)
    after the plan was loaded and before it is stored."""
    sessionmaker = client.app.state.resources.sessionmaker  # type: ignore[attr-defined]
    real_plan = plan_service.plan_deliveries

    def plan_then_lose_the_city(*args: Any, **kwargs: Any) -> Any:
        plan = real_plan(*args, **kwargs)
        with sessionmaker() as session:
            session.execute(delete(City).where(City.id == city_id))
            session.commit()
        return plan

    monkeypatch.setattr(plan_service, "plan_deliveries", plan_then_lose_the_city)
    job = _job(client, city_id)
    headers = {"Idempotency-Key": "raced"}
    assert_problem(client.post("/v1/plans", json=job, headers=headers), 404, "city_not_found")
    assert_problem(client.post("/v1/plans", json=job, headers=headers), 404, "city_not_found")
    assert_problem(client.get(f"/v1/cities/{city_id}"), 404, "city_not_found")


def test_an_unsafe_path_stays_a_visible_500_with_the_request_id(
    client: TestClient, city_id: str, monkeypatch: pytest.MonkeyPatch, caplog: Any
) -> None:
    """A path failing the core's own verifier is a bug: never passed off as a 4xx, answered
    problem+json 500 `internal_error` with the request id, and logged with it."""

    def unsafe_leg(*_args: Any, **_kwargs: Any) -> Any:
        raise UnsafePathError("planned path failed verification: clearance 1.2 m")

    resources = client.app.state.resources  # type: ignore[attr-defined]
    monkeypatch.setattr(resources, "leg_planner", unsafe_leg)
    path = _path(client, city_id)
    with caplog.at_level(logging.ERROR, logger="app.errors"):
        response = client.post("/v1/paths", json=path, headers={"X-Request-ID": "req-unsafe-1"})
    body = assert_problem(response, 500, "internal_error")
    assert body["request_id"] == "req-unsafe-1" == response.headers["X-Request-ID"]
    logged = [record for record in caplog.records if "req-unsafe-1" in record.getMessage()]
    assert logged and logged[0].exc_info is not None
    assert "UnsafePathError" in logged[0].getMessage()
