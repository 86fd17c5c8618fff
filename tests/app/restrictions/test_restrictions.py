"""Restriction uploads: versioned sets with ETag/If-Match, strict checks by feature index,
temporary volumes, and the F3548 Volume4D form."""

from __future__ import annotations

from typing import Any

import pytest
from fastapi.testclient import TestClient

from tests.app.helpers import assert_problem, city_with_buildings, collection, lonlat
from tests.app.restrictions.helpers import area, circle


def test_put_get_and_replace_with_etags(client: TestClient) -> None:
    city_id = city_with_buildings(client)
    url = f"/v1/cities/{city_id}/restrictions"
    assert client.get(url).headers["ETag"] == '"0"'
    first = client.put(
        url,
        json=collection(
            circle(0, 0, 50, "tfr", name="Fire", reason="helicopters", ceiling_m=120),
            area(
                -100,
                60,
                40,
                40,
                "stadium",
                kind="altitude_limit",
                max_altitude_m=30,
                valid_from="2026-01-01T10:00:00Z",
                valid_until="2026-01-01T13:00:00+02:00",
            ),
        ),
    )
    assert first.status_code == 200, first.text
    assert first.headers["ETag"] == '"1"'
    assert first.json()["restriction_count"] == 2
    body = client.get(url).json()
    assert body["version"] == 1 and body["altitude_reference"] == "AGL"
    tfr, stadium = body["features"]
    assert tfr["id"] == "tfr" and tfr["geometry"]["type"] == "Point"
    assert (
        tfr["properties"].items()
        >= {
            "kind": "no_fly",
            "radius_m": 50.0,
            "floor_m": 0.0,
            "ceiling_m": 120.0,
            "name": "Fire",
            "reason": "helicopters",
            "source": "uploaded",
            "active_now": True,
        }.items()
    )
    assert stadium["properties"]["kind"] == "altitude_limit"
    assert stadium["properties"]["max_altitude_m"] == 30.0
    assert stadium["properties"]["active_now"] is False  # it was in January
    stale = client.put(url, json=collection(circle(0, 0, 10)), headers={"If-Match": '"0"'})
    assert_problem(stale, 412, "precondition_failed")
    assert stale.headers["ETag"] == '"1"'
    second = client.put(url, json=collection(circle(0, 0, 10)), headers={"If-Match": '"1"'})
    assert second.status_code == 200 and second.headers["ETag"] == '"2"'
    [only] = client.get(url).json()["features"]
    assert only["properties"]["radius_m"] == 10.0 and only["id"] not in ("tfr", "stadium")


BAD: list[tuple[str, dict[str, Any]]] = [
    (
        "self_intersection",
        {
            "type": "Feature",
            "geometry": {
                "type": "Polygon",
                "coordinates": [
                    [lonlat(0, 0), lonlat(50, 50), lonlat(50, 0), lonlat(0, 50), lonlat(0, 0)]
                ],
            },
            "properties": {},
        },
    ),
    ("floor_above_ceiling", circle(0, 0, 30, floor_m=80, ceiling_m=40)),
    (
        "floor_above_ceiling",
        circle(0, 0, 30, kind="altitude_limit", max_altitude_m=50, ceiling_m=50),
    ),
    (
        "valid_until_before_valid_from",
        circle(0, 0, 30, valid_from="2026-01-02T00:00:00Z", valid_until="2026-01-01T00:00:00Z"),
    ),
    ("invalid_radius_m", circle(0, 0, 0)),
    ("invalid_radius_m", circle(0, 0, -5)),
    ("missing_radius_m", circle(0, 0, None)),
    ("outside_coverage", circle(5000, 5000, 100)),
    ("invalid_kind", circle(0, 0, 30, kind="danger")),
    ("missing_max_altitude_m", circle(0, 0, 30, kind="altitude_limit")),
    ("invalid_valid_from", circle(0, 0, 30, valid_from="2026-01-01T00:00:00")),
    ("invalid_floor_m", circle(0, 0, 30, floor_m=-1)),
]


@pytest.mark.parametrize(
    ("reason", "feature"), BAD, ids=[f"{r}-{i}" for i, (r, _) in enumerate(BAD)]
)
def test_a_bad_feature_is_refused_by_index_and_nothing_is_stored(
    client: TestClient, reason: str, feature: dict[str, Any]
) -> None:
    city_id = city_with_buildings(client)
    url = f"/v1/cities/{city_id}/restrictions"
    response = client.put(url, json=collection(circle(0, 0, 20, "good"), feature))
    body = assert_problem(response, 422, "invalid_features")
    assert [(e["index"], e["reason"]) for e in body["errors"]] == [(1, reason)]
    assert client.get(url).json() == {
        "type": "FeatureCollection",
        "altitude_reference": "AGL",
        "city_id": city_id,
        "version": 0,
        "features": [],
    }


def test_duplicate_ids_are_refused(client: TestClient) -> None:
    city_id = city_with_buildings(client)
    response = client.put(
        f"/v1/cities/{city_id}/restrictions",
        json=collection(circle(0, 0, 20, "a"), circle(10, 0, 20, "a")),
    )
    body = assert_problem(response, 422, "invalid_features")
    assert [(e["index"], e["reason"]) for e in body["errors"]] == [(1, "duplicate_id")]


def test_temporary_restrictions_are_posted_read_and_deleted(client: TestClient) -> None:
    city_id = city_with_buildings(client)
    url = f"/v1/cities/{city_id}/restrictions"
    client.put(url, json=collection(area(-100, -100, 30, 30, "standing")))
    posted = client.post(
        url, json=circle(40, 40, 25, name="Crane", valid_until="2099-01-01T00:00:00Z")
    )
    assert posted.status_code == 201, posted.text
    rid = posted.json()["id"]
    assert posted.headers["Location"] == f"{url}/{rid}"
    assert posted.json()["properties"]["source"] == "temporary"
    one = client.get(f"{url}/{rid}")
    assert one.status_code == 200 and one.json()["properties"]["name"] == "Crane"
    # A new upload replaces the set, not the temporary volume.
    client.put(url, json=collection(area(-100, -100, 30, 30, "standing2")))
    assert [f["id"] for f in client.get(url).json()["features"]] == ["standing2", rid]
    assert client.delete(f"{url}/{rid}").status_code == 204
    assert_problem(client.get(f"{url}/{rid}"), 404, "restriction_not_found")
    assert_problem(client.delete(f"{url}/{rid}"), 404, "restriction_not_found")
    bad = client.post(url, json=circle(40, 40, 0))
    assert [
        (e["index"], e["reason"]) for e in assert_problem(bad, 422, "invalid_features")["errors"]
    ] == [(0, "invalid_radius_m")]


def test_volume4d_form_follows_astm_f3548(client: TestClient) -> None:
    city_id = city_with_buildings(client)
    url = f"/v1/cities/{city_id}/restrictions"
    client.put(
        url,
        json=collection(
            circle(
                0, 0, 50, "tfr", floor_m=20, ceiling_m=120, valid_until="2026-01-01T12:00:00+02:00"
            ),
            area(-100, 60, 40, 40, "limit", kind="altitude_limit", max_altitude_m=30),
        ),
    )
    assert_problem(client.get(f"{url}/tfr", params={"format": "volume4d"}), 422, "validation_error")
    tfr = client.get(f"{url}/tfr", params={"format": "volume4d", "ground_w84_m": 40}).json()
    [volume] = tfr["volumes"]
    assert volume["volume"]["outline_circle"]["radius"] == {"value": 50.0, "units": "M"}
    assert volume["volume"]["altitude_lower"] == {"value": 60.0, "reference": "W84", "units": "M"}
    assert volume["volume"]["altitude_upper"]["value"] == 160.0
    assert volume["time_end"] == {"value": "2026-01-01T10:00:00Z", "format": "RFC3339"}
    assert "time_start" not in volume
    limit = client.get(f"{url}/limit", params={"format": "volume4d", "ground_w84_m": 0}).json()
    [volume] = limit["volumes"]
    assert len(volume["volume"]["outline_polygon"]["vertices"]) == 4
    assert volume["volume"]["altitude_lower"]["value"] == 30.0
    assert "altitude_upper" not in volume["volume"]


def test_restrictions_of_a_missing_city_are_404(client: TestClient) -> None:
    assert_problem(client.get("/v1/cities/nope/restrictions"), 404, "city_not_found")
