"""Uploads of the real Tokyo (PLATEAU) and Helsinki (OSM) exports from ../shared/data/, with
the height options each needs, then a path planned in each. Skipped where the data is absent."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from tests.app.helpers import new_city

DATA = Path(__file__).resolve().parents[3].parent / "shared" / "data"


def _document(name: str) -> Any:
    path = DATA / name
    if not path.exists():
        pytest.skip(f"{path} is absent")
    return json.loads(path.read_bytes())


def _path(client: TestClient, city_id: str, start: list[float], goal: list[float]) -> Any:
    vehicle_id = client.post("/v1/vehicles", json={}).json()["id"]
    return client.post(
        "/v1/paths",
        json={
            "city_id": city_id,
            "vehicle_id": vehicle_id,
            "start": start,
            "goal": goal,
            "payload_kg": 1.0,
        },
    )


@pytest.mark.slow
def test_tokyo_marunouchi_upload_and_path(client: TestClient) -> None:
    document = _document("tokyo-marunouchi-buildings.geojson")
    city_id = new_city(client)
    strict = client.put(
        f"/v1/cities/{city_id}/buildings",
        json=document,
        params={"height_property": "measuredHeight", "id_property": "plateau_building_id"},
    )
    assert strict.status_code == 422
    reasons = {error["reason"] for error in strict.json()["errors"]}
    assert reasons == {"missing_height"} and len(strict.json()["errors"]) == 5
    began = time.perf_counter()
    response = client.put(
        f"/v1/cities/{city_id}/buildings",
        json=document,
        params={
            "height_property": "measuredHeight",
            "default_height_m": 10,
            "id_property": "plateau_building_id",
        },
    )
    elapsed = time.perf_counter() - began
    assert response.status_code == 200, response.text
    assert response.json()["building_count"] == 9213
    assert elapsed < 20
    page = client.get(f"/v1/cities/{city_id}/buildings", params={"limit": 3}).json()
    assert [f["id"] for f in page["features"]] == [
        feature["properties"]["plateau_building_id"] for feature in document["features"][:3]
    ]
    path = _path(client, city_id, [139.7627843, 35.6839825], [139.7601333, 35.6782813])
    assert path.status_code == 200, path.text
    assert path.json()["properties"]["city_version"] == 1


def test_helsinki_buildings_and_stations(client: TestClient) -> None:
    document = _document("helsinki-buildings.geojson")
    city_id = new_city(client)
    response = client.put(
        f"/v1/cities/{city_id}/buildings",
        json=document,
        params={
            "height_property": "height_m",
            "levels_property": "levels",
            "default_height_m": 12,
            "id_property": "osm_id",
        },
    )
    assert response.status_code == 200, response.text
    assert response.json()["building_count"] == 572
    sources: dict[str, int] = {}
    cursor = None
    while True:
        params: dict[str, Any] = {"limit": 1000}
        if cursor:
            params["cursor"] = cursor
        page = client.get(f"/v1/cities/{city_id}/buildings", params=params).json()
        for feature in page["features"]:
            source = feature["properties"]["height_source"]
            sources[source] = sources.get(source, 0) + 1
        cursor = page["next_cursor"]
        if cursor is None:
            break
    assert sources == {"property": 34, "levels": 232, "default": 306}
    # Two of the four OSM stations are car chargers inside parking garages, 2-3 m from a
    # building's outline: a drone cannot use them, and the upload says so.
    stations_document = _document("helsinki-charging-stations.geojson")
    refused = client.put(f"/v1/cities/{city_id}/charging-stations", json=stations_document)
    assert refused.status_code == 422, refused.text
    assert refused.json()["code"] == "station_in_safety_zone"
    assert [(e["index"], e["reason"]) for e in refused.json()["errors"]] == [
        (2, "in_safety_zone"),
        (3, "in_safety_zone"),
    ]
    stations_document["features"] = stations_document["features"][:2]
    stations = client.put(f"/v1/cities/{city_id}/charging-stations", json=stations_document)
    assert stations.status_code == 200 and stations.json()["station_count"] == 2
    path = _path(client, city_id, [24.9445459, 60.176438], [24.9406092, 60.1746928])
    assert path.status_code == 200, path.text


def test_helsinki_raised_buildings(client: TestClient) -> None:
    """OSM's `min_height`: seven roofs and building parts start above the ground; four church
    parts start at 18 m but have no height (12 m by default), so strict mode refuses them and
    skip mode stands them on the ground."""
    document = _document("helsinki-buildings.geojson")
    city_id = new_city(client)
    params = {
        "height_property": "height_m",
        "levels_property": "levels",
        "default_height_m": 12,
        "id_property": "osm_id",
        "min_height_property": "min_height_tag",
    }
    strict = client.put(f"/v1/cities/{city_id}/buildings", json=document, params=params)
    assert strict.status_code == 422, strict.text
    assert [e["reason"] for e in strict.json()["errors"]] == ["invalid_min_height"] * 4
    skip = client.put(
        f"/v1/cities/{city_id}/buildings", json=document, params={**params, "on_invalid": "skip"}
    )
    assert skip.status_code == 200, skip.text
    assert [r["action"] for r in skip.json()["repairs"]] == ["ground_min_height"] * 4
    page = client.get(f"/v1/cities/{city_id}/buildings", params={"limit": 1000}).json()
    raised = {
        f["id"]: (f["properties"]["min_height_m"], f["properties"]["height_m"])
        for f in page["features"]
        if f["properties"]["min_height_m"] > 0
    }
    assert raised == {
        "way/31719985": (2.5, 4.0),
        "way/396370139": (10.0, 18.0),
        "way/396370569": (16.0, 18.0),
        "way/396371418": (16.0, 18.0),
        "way/396371905": (16.0, 18.0),
        "way/419479426": (37.0, 41.0),
        "way/419479427": (39.8, 40.2),
    }
