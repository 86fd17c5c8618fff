"""Charging stations: replace the set, read it back, and refuse bad points."""

from __future__ import annotations

from typing import Any

import pytest
from fastapi.testclient import TestClient

from tests.app.helpers import assert_problem, city_with_buildings, collection, lonlat, new_city


def _station(station_id: Any, coordinates: Any, **properties: Any) -> dict[str, Any]:
    return {
        "type": "Feature",
        "id": station_id,
        "properties": properties,
        "geometry": {"type": "Point", "coordinates": coordinates},
    }


def test_replace_and_list(client: TestClient) -> None:
    city_id = city_with_buildings(client)
    url = f"/v1/cities/{city_id}/charging-stations"
    document = collection(
        _station("s1", lonlat(50, 50), name="One"),
        _station("s2", lonlat(50, -50)),
        _station(7, lonlat(-50, 50)),
    )
    assert client.put(url, json=document).json()["station_count"] == 3
    page = client.get(url, params={"limit": 2})
    assert page.headers["content-type"].startswith("application/geo+json")
    body = page.json()
    assert body["altitude_reference"] == "AGL"
    assert [f["properties"]["id"] for f in body["features"]] == ["s1", "s2"]
    assert body["features"][0]["properties"]["name"] == "One"
    rest = client.get(url, params={"cursor": body["next_cursor"]}).json()
    assert [f["id"] for f in rest["features"]] == ["7"]
    client.put(url, json=collection(_station("s9", lonlat(-50, -50))))
    assert [f["id"] for f in client.get(url).json()["features"]] == ["s9"]


@pytest.mark.parametrize(
    ("reason", "feature"),
    [
        (
            "unsupported_geometry_type",
            {
                "type": "Feature",
                "geometry": {"type": "Polygon", "coordinates": []},
                "properties": {},
            },
        ),
        ("invalid_coordinates", _station("x", [24.9])),
        ("invalid_coordinates", _station("x", ["24.9", 60.1])),
        ("invalid_coordinates", _station("x", [True, 60.1])),
        ("coordinates_out_of_range", _station("x", [24.9, 91])),
        ("station_not_on_ground", _station("x", [24.9, 60.1, 30])),
        ("invalid_id", _station(["x"], [24.9, 60.1])),
        ("invalid_name", _station("x", [24.9, 60.1], name=5)),
        ("duplicate_id", _station("s1", [24.9, 60.1])),
        ("not_a_feature", {"type": "Point", "coordinates": [24.9, 60.1]}),
    ],
)
def test_bad_station_stores_nothing(
    client: TestClient, reason: str, feature: dict[str, Any]
) -> None:
    city_id = city_with_buildings(client)
    url = f"/v1/cities/{city_id}/charging-stations"
    client.put(url, json=collection(_station("s0", lonlat(50, 50))))
    body = assert_problem(
        client.put(url, json=collection(_station("s1", lonlat(51, 51)), feature)),
        422,
        "invalid_features",
    )
    assert [(e["index"], e["reason"]) for e in body["errors"]] == [(1, reason)]
    assert [f["id"] for f in client.get(url).json()["features"]] == ["s0"]


def test_bad_documents(client: TestClient) -> None:
    city_id = new_city(client)
    url = f"/v1/cities/{city_id}/charging-stations"
    assert_problem(client.put(url, json={"type": "Feature"}), 422, "invalid_geojson")
    assert_problem(
        client.put(url, content=b"[", headers={"content-type": "application/json"}),
        400,
        "malformed_json",
    )
    assert_problem(
        client.put("/v1/cities/none/charging-stations", json=collection()), 404, "city_not_found"
    )
    assert_problem(client.get("/v1/cities/none/charging-stations"), 404, "city_not_found")


def test_a_station_on_the_far_side_of_the_world_is_refused(client: TestClient) -> None:
    """Today's code accepted it, and every plan in the city then failed `outside_city`."""
    city_id = city_with_buildings(client)
    url = f"/v1/cities/{city_id}/charging-stations"
    far = _station("antipode", [-155.0615, -60.1699])
    body = assert_problem(
        client.put(url, json=collection(_station("ok", lonlat(50, 50)), far)),
        422,
        "outside_coverage",
    )
    assert [(e["index"], e["id"], e["reason"]) for e in body["errors"]] == [
        (1, "antipode", "outside_city")
    ]
    beyond = _station("beyond", lonlat(2_000, 0))
    body = assert_problem(client.put(url, json=collection(beyond)), 422, "outside_coverage")
    assert [(e["index"], e["id"], e["reason"]) for e in body["errors"]] == [
        (0, "beyond", "outside_coverage")
    ]
    assert client.get(url).json()["features"] == []


def test_a_station_inside_a_safety_zone_is_refused(client: TestClient) -> None:
    city_id = city_with_buildings(client)  # block b11 spans -15..15 m
    url = f"/v1/cities/{city_id}/charging-stations"
    document = collection(
        _station("street", lonlat(50, 50)),
        _station("on-roof", lonlat(0, 0)),
        _station("beside", lonlat(18, 0)),
    )
    body = assert_problem(client.put(url, json=document), 422, "station_in_safety_zone")
    assert [(e["index"], e["id"], e["reason"]) for e in body["errors"]] == [
        (1, "on-roof", "in_safety_zone"),
        (2, "beside", "in_safety_zone"),
    ]
    assert client.get(url).json()["features"] == []


def test_stations_need_buildings_to_be_checked(client: TestClient) -> None:
    city_id = new_city(client, [24.9384, 60.1699])
    url = f"/v1/cities/{city_id}/charging-stations"
    assert_problem(
        client.put(url, json=collection(_station("s", lonlat(0, 0)))), 409, "no_buildings"
    )
    assert client.put(url, json=collection()).json()["station_count"] == 0
