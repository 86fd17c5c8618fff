"""Liveness, readiness (migrated or not, database reachable or not) and metrics."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from fastapi.testclient import TestClient

from app.factory import create_app
from app.settings import Settings
from tests.app.helpers import assert_problem, city_with_buildings, lonlat


def test_healthz(client: TestClient) -> None:
    assert client.get("/healthz").json() == {"status": "ok"}


def test_readyz_when_migrated(client: TestClient) -> None:
    response = client.get("/readyz")
    assert response.status_code == 200
    assert response.json()["status"] == "ready"


def test_readyz_when_not_migrated(tmp_path: Path) -> None:
    settings = Settings(database_url=f"sqlite:///{tmp_path / 'empty.db'}", migrate_on_startup=False)
    with TestClient(create_app(settings)) as client:
        assert_problem(client.get("/readyz"), 503, "not_ready")
        assert client.get("/healthz").status_code == 200


def test_readyz_when_database_unreachable() -> None:
    settings = Settings(
        database_url="postgresql+psycopg://nobody@127.0.0.1:1/none", migrate_on_startup=False
    )
    with TestClient(create_app(settings)) as client:
        body = assert_problem(client.get("/readyz"), 503, "not_ready")
        assert "unreachable" in body["detail"]


def test_startup_migrates_a_fresh_database(tmp_path: Path) -> None:
    key = "fresh-admin-key-0123456789abcdef"
    settings = Settings(
        database_url=f"sqlite:///{tmp_path / 'var' / 'fresh.db'}", admin_api_key=key
    )
    with TestClient(create_app(settings)) as client:
        assert client.get("/readyz").status_code == 200
        headers = {"Authorization": f"Bearer {key}"}
        assert client.post("/v1/cities", json={"name": "x"}, headers=headers).status_code == 201


def test_metrics_exposition(client: TestClient) -> None:
    city_id = city_with_buildings(client)
    vehicle_id = client.post("/v1/vehicles", json={}).json()["id"]
    client.post(
        "/v1/paths",
        json={
            "city_id": city_id,
            "vehicle_id": vehicle_id,
            "start": lonlat(0, 0),
            "goal": lonlat(200, 0),
        },
    )
    client.get("/v1/cities/nope")
    response = client.get("/metrics")
    assert response.status_code == 200
    assert response.headers["content-type"].startswith("text/plain")
    text = response.text
    assert (
        'planner_http_request_duration_seconds_count{method="GET",'
        'route="/v1/cities/{city_id}",status="404"} 1.0'
    ) in text
    assert "planner_buildings_loaded" in text
    assert 'planner_planning_duration_seconds_bucket{kind="path",le="60.0"} 1.0' in text


def test_apps_do_not_share_metrics(
    client: TestClient, make_client: Callable[..., TestClient]
) -> None:
    client.get("/healthz")
    other = make_client()
    assert 'route="/healthz"' not in other.get("/metrics").text
