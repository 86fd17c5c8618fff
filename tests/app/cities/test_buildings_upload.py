"""Building uploads: heights, versions, envelopes, and every kind of bad input answering 4xx
problem+json with nothing stored."""

from __future__ import annotations

import json
import threading
from typing import Any

import pytest
from fastapi.testclient import TestClient

from tests.app.helpers import (
    assert_problem,
    box,
    building,
    city_with_buildings,
    collection,
    grid_city,
    new_city,
)


def _put(client: TestClient, city_id: str, document: Any, **params: Any) -> Any:
    return client.put(f"/v1/cities/{city_id}/buildings", json=document, params=params)


def _versions_unchanged(client: TestClient, city_id: str, version: int, count: int) -> None:
    city = client.get(f"/v1/cities/{city_id}").json()
    assert (city["building_version"], city["building_count"]) == (version, count)


def test_upload_and_read_back_with_envelopes(client: TestClient) -> None:
    city_id = new_city(client)
    response = _put(client, city_id, grid_city())
    assert response.status_code == 200
    result = response.json()
    assert (result["version"], result["building_count"], result["skipped"]) == (1, 9, [])
    page = client.get(f"/v1/cities/{city_id}/buildings", params={"limit": 5})
    assert page.headers["content-type"].startswith("application/geo+json")
    body = page.json()
    assert body["altitude_reference"] == "AGL"
    assert body["version"] == 1 and len(body["features"]) == 5
    feature = body["features"][0]
    assert feature["id"] == "b00"
    assert feature["geometry"]["type"] == "Polygon"
    (envelope,) = feature["properties"]["envelopes"]
    assert envelope["semi_major_m"] >= envelope["semi_minor_m"] >= 15.0 + 5.0 - 1e-6
    assert envelope["roof_m"] == pytest.approx(30.0)
    rest = client.get(
        f"/v1/cities/{city_id}/buildings", params={"cursor": body["next_cursor"]}
    ).json()
    assert len(rest["features"]) == 4 and rest["next_cursor"] is None


def test_each_upload_is_a_new_version_replacing_the_set(client: TestClient) -> None:
    city_id = city_with_buildings(client)
    response = _put(client, city_id, grid_city(count=2))
    assert response.json()["version"] == 2
    _versions_unchanged(client, city_id, 2, 4)
    ids = [f["id"] for f in client.get(f"/v1/cities/{city_id}/buildings").json()["features"]]
    assert ids == ["b00", "b01", "b10", "b11"]


def test_empty_collection_clears_the_set_only_when_allowed(client: TestClient) -> None:
    city_id = city_with_buildings(client)
    assert_problem(_put(client, city_id, collection()), 422, "empty_upload")
    _versions_unchanged(client, city_id, 1, 9)
    response = _put(client, city_id, collection(), allow_empty="true")
    assert response.json()["building_count"] == 0
    _versions_unchanged(client, city_id, 2, 0)


def test_height_property_levels_and_default(client: TestClient) -> None:
    city_id = new_city(client)
    document = collection(
        building(0, 0, height=None, feature_id="measured", measuredHeight=42.5),
        building(100, 0, height=None, feature_id="levels", **{"building:levels": 4}),
        building(200, 0, height=None, feature_id="string", measuredHeight="12.5"),
        building(300, 0, height=None, feature_id="none"),
    )
    strict = _put(client, city_id, document, height_property="measuredHeight")
    body = assert_problem(strict, 422, "invalid_features")
    assert [(e["index"], e["id"], e["reason"]) for e in body["errors"]] == [
        (3, "none", "missing_height")
    ]
    _versions_unchanged(client, city_id, 0, 0)
    ok = _put(client, city_id, document, height_property="measuredHeight", default_height_m=9)
    assert ok.status_code == 200
    props = {
        f["id"]: f["properties"]
        for f in client.get(f"/v1/cities/{city_id}/buildings").json()["features"]
    }
    assert props["measured"]["height_m"] == 42.5
    assert (props["levels"]["height_m"], props["levels"]["height_source"]) == (12.0, "levels")
    assert props["string"]["height_m"] == 12.5
    assert (props["none"]["height_m"], props["none"]["height_source"]) == (9.0, "default")


def test_overlapping_outlines_and_parts_upload(client: TestClient) -> None:
    city_id = new_city(client)
    outline = building(0, 0, size_m=40, feature_id="outline", height=20)
    part = building(10, 10, size_m=15, feature_id="part", height=35, **{"building:part": "yes"})
    neighbour = building(39.9, 0, size_m=30, feature_id="overlapping", height=18)
    multi = {
        "type": "Feature",
        "id": "multi",
        "properties": {"height": 10},
        "geometry": {
            "type": "MultiPolygon",
            "coordinates": [box(200, 0, 10, 10), box(220, 0, 10, 10)],
        },
    }
    response = _put(client, city_id, collection(outline, part, neighbour, multi))
    assert response.status_code == 200, response.text
    assert response.json()["building_count"] == 4


BAD_FEATURES: list[tuple[str, dict[str, Any]]] = [
    ("not_a_feature", {"type": "Point", "coordinates": [0, 0]}),
    ("missing_geometry", {"type": "Feature", "geometry": None, "properties": {"height": 5}}),
    (
        "unsupported_geometry_type",
        {
            "type": "Feature",
            "properties": {"height": 5},
            "geometry": {"type": "LineString", "coordinates": [[24.9, 60.1], [24.91, 60.1]]},
        },
    ),
    (
        "invalid_geometry",
        {
            "type": "Feature",
            "properties": {"height": 5},
            "geometry": {
                "type": "Polygon",
                "coordinates": [
                    [[24.93, 60.16], [24.94, 60.17], [24.94, 60.16], [24.93, 60.17], [24.93, 60.16]]
                ],
            },
        },
    ),
    (
        "empty_geometry",
        {
            "type": "Feature",
            "properties": {"height": 5},
            "geometry": {"type": "Polygon", "coordinates": []},
        },
    ),
    (
        "invalid_coordinates",
        {
            "type": "Feature",
            "properties": {"height": 5},
            "geometry": {"type": "Polygon", "coordinates": [[]]},
        },
    ),
    (
        "invalid_coordinates",
        {
            "type": "Feature",
            "properties": {"height": 5},
            "geometry": {
                "type": "Polygon",
                "coordinates": [[["24.9", 60.1], [24.91, 60.1], [24.91, 60.11], ["24.9", 60.1]]],
            },
        },
    ),
    (
        "too_few_positions",
        {
            "type": "Feature",
            "properties": {"height": 5},
            "geometry": {
                "type": "Polygon",
                "coordinates": [[[24.9, 60.1], [24.91, 60.1], [24.9, 60.1]]],
            },
        },
    ),
    (
        "unclosed_ring",
        {
            "type": "Feature",
            "properties": {"height": 5},
            "geometry": {
                "type": "Polygon",
                "coordinates": [[[24.9, 60.1], [24.91, 60.1], [24.91, 60.11], [24.9, 60.11]]],
            },
        },
    ),
    (
        "coordinates_out_of_range",
        {
            "type": "Feature",
            "properties": {"height": 5},
            "geometry": {
                "type": "Polygon",
                "coordinates": [[[190.0, 60.1], [190.1, 60.1], [190.1, 60.11], [190.0, 60.1]]],
            },
        },
    ),
    (
        "coordinates_out_of_range",
        {
            "type": "Feature",
            "properties": {"height": 5},
            "geometry": {
                "type": "Polygon",
                "coordinates": [[[24.9, 95.0], [24.91, 95.0], [24.91, 95.1], [24.9, 95.0]]],
            },
        },
    ),
    ("outside_city", building(200_000, 0)),
    ("invalid_height", building(0, 0, height=-3)),
    ("invalid_height", building(0, 0, height=0)),
    ("invalid_height", building(0, 0, height="tall")),
    ("invalid_height", building(0, 0, height=True)),
    ("invalid_height", building(0, 0, height="nan")),
    ("absurd_height", building(0, 0, height=5000)),
    ("absurd_height", building(0, 0) | {"properties": {"building:levels": 1000}}),
    ("invalid_id", building(0, 0, feature_id=None, id=["list"])),
    (
        "invalid_properties",
        {
            "type": "Feature",
            "properties": [1],
            "geometry": {"type": "Polygon", "coordinates": box(0, 0, 5, 5)},
        },
    ),
]


@pytest.mark.parametrize(
    ("reason", "feature"), BAD_FEATURES, ids=[f"{i}-{r}" for i, (r, _) in enumerate(BAD_FEATURES)]
)
def test_bad_feature_rejected_and_nothing_stored(
    client: TestClient, reason: str, feature: dict[str, Any]
) -> None:
    city_id = city_with_buildings(client)
    document = collection(building(0, 300, feature_id="good"), feature)
    body = assert_problem(_put(client, city_id, document), 422, "invalid_features")
    assert [(e["index"], e["reason"]) for e in body["errors"]] == [(1, reason)]
    _versions_unchanged(client, city_id, 1, 9)


def test_every_bad_feature_is_listed(client: TestClient) -> None:
    city_id = new_city(client)
    features = [building(i * 100, 0, feature_id=f"f{i}") for i in range(4)]
    features[1]["properties"]["height"] = -1
    features[3]["geometry"]["type"] = "Point"
    body = assert_problem(_put(client, city_id, collection(*features)), 422, "invalid_features")
    assert [(e["index"], e["id"]) for e in body["errors"]] == [(1, "f1"), (3, "f3")]


def test_skip_stores_what_has_an_area_and_lists_the_rest(client: TestClient) -> None:
    city_id = new_city(client)
    features = [building(i * 100, 0, feature_id=f"f{i}") for i in range(4)]
    features[2]["properties"]["height"] = None
    features[3]["geometry"] = {
        "type": "Point",
        "coordinates": features[3]["geometry"]["coordinates"][0][0],
    }
    response = _put(client, city_id, collection(*features), on_invalid="skip")
    assert response.status_code == 200
    result = response.json()
    assert result["building_count"] == 3
    assert [(e["index"], e["id"], e["reason"]) for e in result["skipped"]] == [
        (3, "f3", "unsupported_geometry_type")
    ]
    assert [(r["index"], r["id"], r["reason"], r["action"]) for r in result["repairs"]] == [
        (2, "f2", "missing_height", "ceiling_height"),
        (3, "f3", "unsupported_geometry_type", "dropped"),
    ]


def test_skip_with_nothing_valid_stores_nothing(client: TestClient) -> None:
    city_id = new_city(client)
    point = {"type": "Point", "coordinates": [24.9, 60.1]}
    response = _put(
        client, city_id, collection(building(0, 0) | {"geometry": point}), on_invalid="skip"
    )
    assert_problem(response, 422, "no_valid_features")
    _versions_unchanged(client, city_id, 0, 0)


def test_duplicate_ids_rejected(client: TestClient) -> None:
    city_id = new_city(client)
    document = collection(building(0, 0, feature_id="a"), building(100, 0, feature_id="a"))
    body = assert_problem(_put(client, city_id, document), 422, "invalid_features")
    assert body["errors"][0]["reason"] == "duplicate_id"


@pytest.mark.parametrize(
    "document",
    [
        [],
        {"type": "Feature"},
        {"type": "FeatureCollection"},
        {"type": "FeatureCollection", "features": {}},
        "FeatureCollection",
        7,
    ],
)
def test_wrong_document_types(client: TestClient, document: Any) -> None:
    city_id = city_with_buildings(client)
    assert_problem(_put(client, city_id, document), 422, "invalid_geojson")
    _versions_unchanged(client, city_id, 1, 9)


@pytest.mark.parametrize(
    "raw",
    [
        b"{",
        b"",
        b'{"type": "FeatureCollection", "features": [NaN]}',
        b'{"type": "FeatureCollection", "features": [], "x": Infinity}',
        b'{"type": "FeatureCollection", "features": [], "x": 1e999}',
        b"\xff\xfe",
    ],
)
def test_malformed_json(client: TestClient, raw: bytes) -> None:
    city_id = city_with_buildings(client)
    response = client.put(
        f"/v1/cities/{city_id}/buildings", content=raw, headers={"content-type": "application/json"}
    )
    assert_problem(response, 400, "malformed_json")
    _versions_unchanged(client, city_id, 1, 9)


@pytest.mark.parametrize(
    "params",
    [
        {"default_height_m": -1},
        {"default_height_m": 0},
        {"default_height_m": "nan"},
        {"default_height_m": 1e9},
        {"on_invalid": "ignore"},
    ],
)
def test_bad_query_parameters(client: TestClient, params: dict[str, Any]) -> None:
    city_id = new_city(client)
    assert_problem(_put(client, city_id, grid_city(), **params), 422, "validation_error")


def test_unknown_city(client: TestClient) -> None:
    assert_problem(_put(client, "missing", grid_city()), 404, "city_not_found")


def test_id_property(client: TestClient) -> None:
    city_id = new_city(client)
    document = collection(building(0, 0, ref="x-1"), building(100, 0, ref="x-2"))
    assert _put(client, city_id, document, id_property="ref").status_code == 200
    ids = [f["id"] for f in client.get(f"/v1/cities/{city_id}/buildings").json()["features"]]
    assert ids == ["x-1", "x-2"]


def test_stale_cursor(client: TestClient) -> None:
    city_id = city_with_buildings(client)
    cursor = client.get(f"/v1/cities/{city_id}/buildings", params={"limit": 2}).json()[
        "next_cursor"
    ]
    _put(client, city_id, grid_city())
    _put(client, city_id, grid_city())
    response = client.get(f"/v1/cities/{city_id}/buildings", params={"cursor": cursor})
    assert_problem(response, 422, "invalid_cursor")
    assert_problem(
        client.get(f"/v1/cities/{city_id}/buildings", params={"cursor": "zz"}),
        422,
        "invalid_cursor",
    )


def test_raw_body_round_trip(client: TestClient) -> None:
    city_id = new_city(client)
    raw = json.dumps(grid_city()).encode()
    response = client.put(
        f"/v1/cities/{city_id}/buildings",
        content=raw,
        headers={"content-type": "application/geo+json"},
    )
    assert response.status_code == 200


def test_concurrent_uploads_get_consecutive_versions(client: TestClient) -> None:
    city_id = city_with_buildings(client)
    statuses: list[int] = []

    def upload() -> None:
        statuses.append(_put(client, city_id, grid_city(count=4)).status_code)

    threads = [threading.Thread(target=upload) for _ in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert statuses == [200] * 4
    _versions_unchanged(client, city_id, 5, 16)
