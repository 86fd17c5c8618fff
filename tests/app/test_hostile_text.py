"""Issue 10.9: heights written as "1_000", in full-width or Arabic-Indic digits, or 1e-300 m
used to pass as buildings; control and bidi-override characters passed in names. All are
refused now, with the field or feature named; ordinary Unicode names still pass."""

from __future__ import annotations

from typing import Any

import pytest
from fastapi.testclient import TestClient

from tests.app.helpers import CENTER as CITY_CENTER
from tests.app.helpers import (
    assert_problem,
    building,
    city_with_buildings,
    collection,
    lonlat,
    new_city,
)

BAD_HEIGHTS: list[Any] = ["1_000", "\uff11\uff10", "\u0661\u0660", "1e-300", 1e-300, "nan", "0x10"]
UNSAFE_NAMES = ["evil\u202etxt.exe", "a\x1b[31mred", "\u2066isolate\u2069", "line\u2028break"]
SAFE_NAMES = ["Zürich Hbf", "東京駅", "São Paulo 🚁", "Tab-free – dash"]


def test_heights_are_ascii_decimals_of_at_least_10_cm(client: TestClient) -> None:
    city = new_city(client, list(CITY_CENTER))
    features = [building(i * 50.0, 0.0, height=height) for i, height in enumerate(BAD_HEIGHTS)]
    response = client.put(f"/v1/cities/{city}/buildings", json=collection(*features))
    body = assert_problem(response, 422, "invalid_features")
    assert [(item["index"], item["reason"]) for item in body["errors"]] == [
        (index, "invalid_height") for index in range(len(BAD_HEIGHTS))
    ]
    levels = building(0.0, 0.0, height=None, **{"building:levels": "\u0663"})
    response = client.put(f"/v1/cities/{city}/buildings", json=collection(levels))
    assert_problem(response, 422, "invalid_features")
    default = client.put(
        f"/v1/cities/{city}/buildings",
        json=collection(building(0.0, 0.0, height=None)),
        params={"default_height_m": 1e-300},
    )
    assert_problem(default, 422, "validation_error")
    good = [building(0.0, 0.0, height=" 12.5 "), building(60.0, 0.0, height="1e2")]
    assert client.put(f"/v1/cities/{city}/buildings", json=collection(*good)).status_code == 200
    assert client.get(f"/v1/cities/{city}").json()["building_count"] == 2


@pytest.mark.parametrize("name", UNSAFE_NAMES)
def test_unsafe_characters_in_names_are_refused(client: TestClient, name: str) -> None:
    for path, body, field in [
        ("/v1/cities", {"name": name}, "body.name"),
        ("/v1/vehicles", {"name": name}, "body.name"),
        ("/v1/keys", {"role": "dispatcher", "tenant": "default", "name": name}, "body.name"),
    ]:
        answer = assert_problem(client.post(path, json=body), 422, "invalid_characters")
        assert [item["field"] for item in answer["errors"]] == [field]
    city = city_with_buildings(client)
    vehicle = client.post("/v1/vehicles", json={}).json()["id"]
    job = {
        "city_id": city,
        "vehicle_id": vehicle,
        "depot": lonlat(-150, -150),
        "deliveries": [{"id": name, "location": lonlat(150, 150), "payload_kg": 1}],
    }
    answer = assert_problem(client.post("/v1/plans", json=job), 422, "invalid_characters")
    assert answer["errors"][0]["field"] == "body.deliveries.0.id"
    point = {"type": "Point", "coordinates": lonlat(0, 0)}
    for feature in (
        {"type": "Feature", "id": name, "geometry": point},
        {"type": "Feature", "id": "s1", "properties": {"name": name}, "geometry": point},
    ):
        response = client.put(f"/v1/cities/{city}/charging-stations", json=collection(feature))
        answer = assert_problem(response, 422, "invalid_features")
        assert answer["errors"][0]["reason"] == "invalid_characters"
    response = client.put(
        f"/v1/cities/{city}/buildings", json=collection(building(0.0, 0.0, feature_id=name))
    )
    answer = assert_problem(response, 422, "invalid_features")
    assert answer["errors"][0]["reason"] == "invalid_characters"
    assert client.get(f"/v1/cities/{city}").json()["building_version"] == 1


def test_ordinary_unicode_names_pass(client: TestClient) -> None:
    for name in SAFE_NAMES:
        assert client.post("/v1/cities", json={"name": name}).json()["name"] == name
        assert client.post("/v1/vehicles", json={"name": name}).status_code == 201
    city = new_city(client, list(CITY_CENTER))
    features = [building(i * 50.0, 0.0, feature_id=name) for i, name in enumerate(SAFE_NAMES)]
    assert client.put(f"/v1/cities/{city}/buildings", json=collection(*features)).status_code == 200
