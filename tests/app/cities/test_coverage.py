"""Nothing unknown is free airspace: every city has a coverage (its buildings' hull grown by
PLANNER_COVERAGE_MARGIN_M, or the operator's polygon); positions and paths outside it are
refused, and a city without buildings refuses every path and plan."""

from __future__ import annotations

from typing import Any

import pytest
from fastapi.testclient import TestClient

from app.demo import demo_buildings
from tests.app.helpers import (
    CENTER,
    assert_problem,
    box,
    city_with_buildings,
    collection,
    grid_city,
    lonlat,
    new_city,
)

README_START_IN_BUILDING = [24.939211, 60.169092]
README_GOAL = [24.942795, 60.170304]


def _vehicle(client: TestClient) -> str:
    vehicle_id: str = client.post("/v1/vehicles", json={}).json()["id"]
    return vehicle_id


def _path(client: TestClient, city_id: str, start: Any, goal: Any, **extra: Any) -> Any:
    body = {"city_id": city_id, "vehicle_id": _vehicle(client), "start": start, "goal": goal}
    return client.post("/v1/paths", json=body | extra)


def _plan(client: TestClient, city_id: str, depot: Any, deliveries: list[Any], **extra: Any) -> Any:
    body = {
        "city_id": city_id,
        "vehicle_id": _vehicle(client),
        "depot": depot,
        "deliveries": deliveries,
        "options": {"method": "savings"},
    }
    return client.post("/v1/plans", json=body | extra)


def _demo_city(client: TestClient) -> str:
    return city_with_buildings(client, demo_buildings())


def _polygon(*corners: tuple[float, float]) -> dict[str, Any]:
    ring = [lonlat(x, y) for x, y in (*corners, corners[0])]
    return {"type": "Polygon", "coordinates": [ring]}


U_COVERAGE = _polygon(
    (-300, -300),
    (300, -300),
    (300, 300),
    (150, 300),
    (150, -150),
    (-150, -150),
    (-150, 300),
    (-300, 300),
)
"""Two arms (x beyond +-150 m) joined south of y = -150 m: the notch between them is outside."""


def test_empty_upload_then_the_readme_safety_zone_path_is_refused(client: TestClient) -> None:
    """The README's start_in_safety_zone example, after an empty upload: today's code planned
    it straight through the (forgotten) building."""
    city_id = _demo_city(client)
    before = _path(client, city_id, README_START_IN_BUILDING, README_GOAL)
    assert_problem(before, 422, "start_in_safety_zone")
    url = f"/v1/cities/{city_id}/buildings"
    assert_problem(client.put(url, json=collection()), 422, "empty_upload")
    assert client.get(f"/v1/cities/{city_id}").json()["building_count"] == 30
    assert client.put(url, json=collection(), params={"allow_empty": "true"}).status_code == 200
    assert_problem(
        _path(client, city_id, README_START_IN_BUILDING, README_GOAL), 409, "no_buildings"
    )
    coverage = client.get(f"/v1/cities/{city_id}/coverage").json()
    assert coverage["geometry"] is None and coverage["properties"]["source"] == "none"


def test_a_city_never_uploaded_gives_no_plans(client: TestClient) -> None:
    city_id = new_city(client, list(CENTER))
    deliveries = [{"id": "p1", "location": lonlat(100, 100), "payload_kg": 1.0}]
    assert_problem(_plan(client, city_id, lonlat(0, 0), deliveries), 409, "no_buildings")
    assert_problem(_path(client, city_id, lonlat(0, 0), lonlat(100, 100)), 409, "no_buildings")


def test_a_parcel_33_km_outside_the_demo_city_is_refused(client: TestClient) -> None:
    city_id = _demo_city(client)
    deliveries = [
        {"id": "near", "location": [24.939211, 60.171112], "payload_kg": 1.0},
        {"id": "far", "location": lonlat(33_000, 0), "payload_kg": 1.0},
    ]
    body = assert_problem(
        _plan(client, city_id, [24.933537, 60.16788], deliveries), 422, "outside_coverage"
    )
    assert [(e["field"], e["index"], e["id"], e["reason"]) for e in body["errors"]] == [
        ("deliveries[1].location", 1, "far", "outside_coverage")
    ]


def test_a_depot_and_path_ends_outside_are_named(client: TestClient) -> None:
    city_id = city_with_buildings(client)  # 3 x 3 blocks within 115 m of the centre
    deliveries = [{"id": "a", "location": lonlat(150, 150), "payload_kg": 1.0}]
    body = assert_problem(
        _plan(client, city_id, lonlat(-400, 0), deliveries), 422, "outside_coverage"
    )
    assert [e["field"] for e in body["errors"]] == ["depot"]
    body = assert_problem(
        _path(client, city_id, lonlat(0, 400), lonlat(400, 0)), 422, "outside_coverage"
    )
    assert [e["field"] for e in body["errors"]] == ["start", "goal"]
    # 100 m beyond the outermost blocks' corners is still covered (PLANNER_COVERAGE_MARGIN_M).
    assert _path(client, city_id, lonlat(-180, -180), lonlat(180, 180)).status_code == 200


def test_the_default_coverage_and_its_margin(make_client: Any) -> None:
    client = make_client(coverage_margin_m=20.0)
    city_id = city_with_buildings(client)
    coverage = client.get(f"/v1/cities/{city_id}/coverage")
    assert coverage.headers["content-type"].startswith("application/geo+json")
    properties = coverage.json()["properties"]
    assert (properties["source"], properties["margin_m"], properties["building_version"]) == (
        "buildings",
        20.0,
        1,
    )
    # The hull of the blocks is 230 m square; grown by 20 m its area is 230^2 + 4*230*20 + pi*20^2.
    assert properties["area_m2"] == pytest.approx(230**2 + 4 * 230 * 20 + 3.14159 * 400, rel=2e-3)
    assert_problem(
        _path(client, city_id, lonlat(-150, -150), lonlat(150, 150)), 422, "outside_coverage"
    )


def test_a_path_that_leaves_an_uploaded_coverage_is_refused(client: TestClient) -> None:
    city_id = city_with_buildings(client)
    url = f"/v1/cities/{city_id}/coverage"
    stored = client.put(url, json={"type": "Feature", "geometry": U_COVERAGE, "properties": {}})
    assert stored.status_code == 200, stored.text
    assert stored.json()["properties"]["source"] == "uploaded"
    body = assert_problem(
        _path(client, city_id, lonlat(-200, 0), lonlat(200, 0)), 422, "outside_coverage"
    )
    (item,) = body["errors"]
    assert item["field"] == "path" and item["index"] >= 0 and "leaves" in item["message"]
    # Along one arm it is fine; the default comes back with DELETE.
    assert _path(client, city_id, lonlat(-200, -250), lonlat(-200, 250)).status_code == 200
    assert client.delete(url).status_code == 204
    assert client.get(url).json()["properties"]["source"] == "buildings"
    assert_problem(
        _path(client, city_id, lonlat(-200, 250), lonlat(-200, -250)), 422, "outside_coverage"
    )


def test_a_declared_empty_area_is_plannable(client: TestClient) -> None:
    """An operator who stores an empty city on purpose and uploads its coverage has said the
    area is free of buildings; without the coverage, nothing is known."""
    city_id = new_city(client, list(CENTER))
    client.put(f"/v1/cities/{city_id}/buildings", json=collection(), params={"allow_empty": "true"})
    assert_problem(_path(client, city_id, lonlat(0, 0), lonlat(300, 0)), 409, "no_buildings")
    square = _polygon((-500, -500), (500, -500), (500, 500), (-500, 500))
    assert client.put(f"/v1/cities/{city_id}/coverage", json=square).status_code == 200
    assert _path(client, city_id, lonlat(0, 0), lonlat(300, 0)).status_code == 200
    assert_problem(_path(client, city_id, lonlat(0, 0), lonlat(600, 0)), 422, "outside_coverage")


@pytest.mark.parametrize(
    ("document", "status", "code"),
    [
        ({"type": "Point", "coordinates": [24.9, 60.1]}, 422, "invalid_coverage"),
        ({"type": "Feature", "geometry": None, "properties": {}}, 422, "invalid_coverage"),
        (
            {
                "type": "Polygon",
                "coordinates": [
                    [lonlat(0, 0), lonlat(100, 100), lonlat(100, 0), lonlat(0, 100), lonlat(0, 0)]
                ],
            },
            422,
            "invalid_coverage",
        ),
        ({"type": "Polygon", "coordinates": box(-60_000, -100, 120_000, 200)}, 422, "outside_city"),
        ({"type": "FeatureCollection", "features": []}, 422, "invalid_coverage"),
        ([1, 2], 422, "invalid_geojson"),
    ],
)
def test_bad_coverages_store_nothing(
    client: TestClient, document: Any, status: int, code: str
) -> None:
    city_id = city_with_buildings(client)
    url = f"/v1/cities/{city_id}/coverage"
    assert_problem(client.put(url, json=document), status, code)
    assert client.get(url).json()["properties"]["source"] == "buildings"


def test_coverage_of_unknown_or_unplaced_cities(client: TestClient) -> None:
    square = _polygon((-500, -500), (500, -500), (500, 500), (-500, 500))
    assert_problem(client.put("/v1/cities/nope/coverage", json=square), 404, "city_not_found")
    assert_problem(client.get("/v1/cities/nope/coverage"), 404, "city_not_found")
    assert_problem(client.delete("/v1/cities/nope/coverage"), 404, "city_not_found")
    unplaced = new_city(client)
    assert_problem(
        client.put(f"/v1/cities/{unplaced}/coverage", json=square), 409, "city_has_no_center"
    )
    assert client.get(f"/v1/cities/{unplaced}/coverage").json()["properties"]["source"] == "none"


def test_only_operators_change_the_coverage(
    client: TestClient, api_keys: dict[str, dict[str, str]]
) -> None:
    city_id = city_with_buildings(client, grid_city())
    url = f"/v1/cities/{city_id}/coverage"
    dispatcher = {"Authorization": f"Bearer {api_keys['default']['dispatcher']}"}
    square = _polygon((-500, -500), (500, -500), (500, 500), (-500, 500))
    assert_problem(client.put(url, json=square, headers=dispatcher), 403, "forbidden")
    assert client.get(url, headers=dispatcher).status_code == 200
