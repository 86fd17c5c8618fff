"""on_invalid=skip never turns a building into empty sky: outlines are repaired, unknown
heights get the default or the ceiling, only what has no area is dropped, and every change is
answered and kept on the version record. Strict mode is unchanged."""

from __future__ import annotations

from typing import Any

import numpy as np
import shapely
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, note, settings
from hypothesis import strategies as st
from shapely.geometry import mapping

from app.cities.repair import CEILING_HEIGHT_M
from core.airspace.coverage import polygonal
from core.model import Building
from core.verify import PrismSet, verify_path
from tests.app.helpers import (
    PROJECTION,
    assert_problem,
    building,
    collection,
    lonlat,
    min_clearance_m,
    new_city,
    to_local,
)

ANCHORS = [
    building(x, y, size_m=20, height=20, feature_id=f"anchor-{k}")
    for k, (x, y) in enumerate([(-220, -220), (200, -220), (-220, 200), (200, 200)])
]
"""Four small blocks at the corners: they make the coverage, the path runs between them."""

BOWTIE = [(-30.0, -30.0), (30.0, 30.0), (30.0, -30.0), (-30.0, 30.0), (-30.0, -30.0)]
"""A 60 m block whose outline crosses itself at the centre (an invalid polygon)."""


def _feature(ring: list[tuple[float, float]], feature_id: str, **properties: Any) -> dict[str, Any]:
    return {
        "type": "Feature",
        "id": feature_id,
        "geometry": {"type": "Polygon", "coordinates": [[lonlat(x, y) for x, y in ring]]},
        "properties": properties,
    }


def _upload(client: TestClient, document: dict[str, Any], **params: Any) -> tuple[str, Any]:
    city_id = new_city(client, [24.9384, 60.1699])
    response = client.put(f"/v1/cities/{city_id}/buildings", json=document, params=params)
    return city_id, response


def _path(
    client: TestClient, city_id: str, start: tuple[float, float], goal: tuple[float, float]
) -> Any:
    vehicle_id = client.post("/v1/vehicles", json={}).json()["id"]
    body = {
        "city_id": city_id,
        "vehicle_id": vehicle_id,
        "start": lonlat(*start),
        "goal": lonlat(*goal),
    }
    return client.post("/v1/paths", json=body)


def _oracle(area: Any, height_m: float) -> dict[str, Any]:
    """A document of one building with a valid outline (local metres to lon/lat) for the
    independent clearance check."""
    lonlat_area = PROJECTION.geometries_to_wgs84(np.array([area], dtype=object))[0]
    return collection(
        {"type": "Feature", "geometry": mapping(lonlat_area), "properties": {"height": height_m}}
    )


def test_a_building_with_a_bad_outline_still_blocks_the_path_through_it(client: TestClient) -> None:
    """Today's code dropped the bowtie in skip mode and flew straight through it."""
    document = collection(*ANCHORS, _feature(BOWTIE, "bowtie", height=80))
    city_id, response = _upload(client, document, on_invalid="skip")
    assert response.status_code == 200, response.text
    result = response.json()
    assert result["building_count"] == 5 and result["skipped"] == []
    assert [(r["index"], r["id"], r["reason"], r["action"]) for r in result["repairs"]] == [
        (4, "bowtie", "invalid_geometry", "outline_repaired")
    ]
    path = _path(client, city_id, (-150, 0), (150, 0))
    assert path.status_code == 200, path.text
    coordinates = path.json()["geometry"]["coordinates"]
    triangles = (
        shapely.Polygon(BOWTIE[:4]).buffer(0).union(shapely.make_valid(shapely.Polygon(BOWTIE)))
    )
    assert min_clearance_m(coordinates, _oracle(triangles, 80.0)) >= 5.0 - 0.01


def test_a_building_without_a_height_reaches_the_ceiling(client: TestClient) -> None:
    document = collection(
        *ANCHORS, building(-20, -20, size_m=40, height=None, feature_id="unknown")
    )
    city_id, response = _upload(client, document, on_invalid="skip")
    assert response.status_code == 200, response.text
    (repair,) = response.json()["repairs"]
    assert (repair["id"], repair["reason"], repair["action"]) == (
        "unknown",
        "missing_height",
        "ceiling_height",
    )
    stored = client.get(f"/v1/cities/{city_id}/buildings").json()["features"][-1]["properties"]
    assert (stored["height_m"], stored["height_source"]) == (CEILING_HEIGHT_M, "ceiling")
    path = _path(client, city_id, (-150, 0), (150, 0))
    assert path.status_code == 200, path.text
    coordinates = path.json()["geometry"]["coordinates"]
    assert max(c[2] for c in coordinates) <= 90.0 + 1e-6  # flown around, never over
    assert (
        min_clearance_m(coordinates, _oracle(shapely.box(-20, -20, 20, 20), CEILING_HEIGHT_M))
        >= 5.0 - 0.01
    )


def test_every_repair_is_answered_and_kept_on_the_version(client: TestClient) -> None:
    square = [(0.0, 0.0), (30.0, 0.0), (30.0, 30.0), (0.0, 30.0)]
    with_bad_hole = building(60, 0, feature_id="courtyard")
    with_bad_hole["geometry"]["coordinates"].append([lonlat(65, 5), lonlat(70, 5), lonlat(65, 5)])
    document = collection(
        _feature(square, "open-ring", height=10),  # 0: ring not closed
        building(-100, 0, height="tall", feature_id="words"),  # 1: invalid height, default given
        building(100, 100, feature_id="open-ring"),  # 2: duplicate id
        {**building(-100, 100, feature_id="listy"), "properties": ["x"]},  # 3: bad properties
        {
            **building(0, -100),
            "geometry": {"type": "LineString", "coordinates": [lonlat(0, 0), lonlat(1, 1)]},
        },  # 4: no area
        with_bad_hole,  # 5: a hole that cannot be read
        building(0, 200, height=5000, feature_id="absurd"),  # 6: absurd height
        building(200, 0, id=["list"]),  # 7: unusable id
    )
    city_id, response = _upload(client, document, on_invalid="skip", default_height_m=12)
    assert response.status_code == 200, response.text
    result = response.json()
    assert result["building_count"] == 7
    repairs = [(r["index"], r["id"], r["reason"], r["action"]) for r in result["repairs"]]
    assert repairs == [
        (0, "open-ring", "unclosed_ring", "ring_closed"),
        (1, "words", "invalid_height", "default_height"),
        (2, "feature-2", "duplicate_id", "id_replaced"),
        (3, "listy", "invalid_properties", "properties_ignored"),
        (4, "4", "unsupported_geometry_type", "dropped"),
        (5, "courtyard", "too_few_positions", "outline_repaired"),
        (6, "absurd", "absurd_height", "ceiling_height"),
        (7, "feature-7", "invalid_id", "id_replaced"),
    ], repairs
    assert [(e["index"], e["reason"]) for e in result["skipped"]] == [
        (4, "unsupported_geometry_type")
    ]
    record = client.get(f"/v1/cities/{city_id}/buildings/versions/1")
    assert record.status_code == 200, record.text
    assert record.json()["repairs"] == result["repairs"]
    assert (record.json()["building_count"], record.json()["skipped_count"]) == (7, 1)
    heights = {
        f["id"]: (f["properties"]["height_m"], f["properties"]["height_source"])
        for f in client.get(f"/v1/cities/{city_id}/buildings").json()["features"]
    }
    assert heights["words"] == (12.0, "default")
    assert heights["absurd"] == (CEILING_HEIGHT_M, "ceiling")
    assert heights["listy"] == (12.0, "default")
    assert_problem(
        client.get(f"/v1/cities/{city_id}/buildings/versions/2"), 404, "version_not_found"
    )


def test_strict_mode_is_unchanged(client: TestClient) -> None:
    document = collection(
        *ANCHORS,
        _feature(BOWTIE, "bowtie", height=80),
        building(0, 100, height=None, feature_id="nohigh"),
    )
    city_id, response = _upload(client, document)
    body = assert_problem(response, 422, "invalid_features")
    assert [(e["index"], e["id"], e["reason"]) for e in body["errors"]] == [
        (4, "bowtie", "invalid_geometry"),
        (5, "nohigh", "missing_height"),
    ]
    assert client.get(f"/v1/cities/{city_id}").json()["building_version"] == 0


def test_a_far_building_is_kept_only_when_it_can_matter(make_client: Any) -> None:
    client = make_client(max_city_radius_m=1_000.0)
    document = collection(
        *ANCHORS,
        building(990, 0, size_m=30, feature_id="edge"),  # straddles the 1 km radius
        building(5_000, 0, feature_id="far"),
    )
    _, response = _upload(client, document, on_invalid="skip")
    assert response.status_code == 200, response.text
    result = response.json()
    assert [(r["id"], r["reason"], r["action"]) for r in result["repairs"]] == [
        ("edge", "outside_city", "kept"),
        ("far", "outside_city", "dropped"),
    ]
    assert result["building_count"] == 5


ring_points = st.lists(
    st.tuples(st.floats(-30, 30, allow_nan=False), st.floats(-30, 30, allow_nan=False)),
    min_size=4,
    max_size=8,
)


def _enclosed_area(ring: list[tuple[float, float]]) -> Any:
    """Every area the ring encloses (each face of the noded ring, whatever its winding), as
    the service receives it (through lon/lat), on a 1 micrometre grid: a face narrower than
    that (a spike along a doubled edge) has no area to keep clear of."""
    xy = to_local([[*lonlat(x, y), 0.0] for x, y in ring])[:, :2]
    faces = shapely.polygonize(shapely.get_parts(shapely.node(shapely.LineString(xy))))
    return polygonal(shapely.set_precision(faces, 1e-6))


def _clearance_m(coordinates: list[list[float]], area: Any, height_m: float) -> float:
    """The core verifier's least clearance of a returned path from one prism (local metres)."""
    prisms = PrismSet([Building(area, height_m, "oracle")])
    return verify_path(to_local(coordinates), prisms, vertical_ends=True).min_clearance_m


@settings(
    max_examples=25,
    derandomize=True,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(
    points=ring_points, height=st.one_of(st.none(), st.floats(20, 80)), goal_y=st.floats(-40, 40)
)
def test_skip_never_flies_through_a_repaired_building(
    client: TestClient, points: list[tuple[float, float]], height: float | None, goal_y: float
) -> None:
    """Random outlines (most of them self-intersecting, some without a height) uploaded with
    on_invalid=skip: no path comes within the safety distance of any area the outline
    encloses, up to its height or, unknown, the ceiling."""
    note(f"ring {points!r}, height {height!r}, goal_y {goal_y!r}")
    ring = [*points, points[0]]
    properties = {} if height is None else {"height": height}
    document = collection(*ANCHORS, _feature(ring, "random", **properties))
    city_id, response = _upload(client, document, on_invalid="skip")
    assert response.status_code == 200, response.text
    area = _enclosed_area(ring)
    if area is None:
        return
    assert response.json()["building_count"] == 5, response.text
    path = _path(client, city_id, (-150, -goal_y), (150, goal_y))
    if path.status_code != 200:
        assert path.json()["code"] in {"no_path", "planning_timeout"}, path.text
        return
    coordinates = path.json()["geometry"]["coordinates"]
    stored_height = CEILING_HEIGHT_M if height is None else height
    assert _clearance_m(coordinates, area, stored_height) >= 5.0 - 0.01
