"""GET /v1/plans/{id}/mission and POST /v1/paths/mission: each format parsed back (pymavlink
for the MAVLink file, an XML parser for KML, QGroundControl's field rules for .plan), the
mission's own positions checked against the uploaded buildings, altitudes relative to the
take-off point."""

from __future__ import annotations

import io
import json
import math
import zipfile
from pathlib import Path
from typing import Any
from xml.etree import ElementTree

import numpy as np
import pytest
from fastapi.testclient import TestClient
from pymavlink import mavwp
from pymavlink.dialects.v20 import common as mavlink

from tests.app.helpers import (
    CENTER,
    assert_problem,
    city_with_buildings,
    grid_city,
    lonlat,
    min_clearance_m,
)

DOCUMENT = grid_city(count=3, spacing_m=120, height=35)
KML = "{http://www.opengis.net/kml/2.2}"


@pytest.fixture
def plan(client: TestClient) -> dict[str, Any]:
    city_id = city_with_buildings(client, DOCUMENT)
    vehicle_id = client.post("/v1/vehicles", json={}).json()["id"]
    job = {
        "city_id": city_id,
        "vehicle_id": vehicle_id,
        "depot": lonlat(-180, -180),
        "deliveries": [
            {"id": "c1", "location": lonlat(180, 180), "payload_kg": 1.0},
            {"id": "c2", "location": lonlat(-60, 180), "payload_kg": 2.0},
        ],
    }
    response = client.post("/v1/plans", json=job)
    assert response.status_code == 201, response.text
    body: dict[str, Any] = response.json()
    body["job"] = job
    return body


def _mission(client: TestClient, plan_id: str, **params: Any) -> Any:
    response = client.get(f"/v1/plans/{plan_id}/mission", params=params)
    assert response.status_code == 200, response.text
    return response


def _check_qgc(document: dict[str, Any]) -> list[dict[str, Any]]:
    """QGroundControl's rules for a .plan, as its loader applies them."""
    assert document["fileType"] == "Plan" and document["version"] == 1
    mission = document["mission"]
    assert mission["version"] == 2
    home = mission["plannedHomePosition"]
    assert len(home) == 3 and all(isinstance(v, float | int) for v in home)
    items = mission["items"]
    assert items, "a plan holds at least one item"
    for number, item in enumerate(items, start=1):
        assert item["type"] == "SimpleItem"
        assert item["doJumpId"] == number
        assert isinstance(item["autoContinue"], bool)
        assert len(item["params"]) == 7
        assert all(p is None or isinstance(p, float | int) for p in item["params"])
        assert item["frame"] in (mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, mavlink.MAV_FRAME_MISSION)
        if item["frame"] == mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT:
            assert item["AltitudeMode"] == 1 and item["Altitude"] == item["params"][6]
    commands = [item["command"] for item in items]
    assert commands[0] == mavlink.MAV_CMD_NAV_TAKEOFF
    assert commands[-1] == mavlink.MAV_CMD_NAV_LAND
    assert set(commands) <= {22, 16, 211, 42600, 21}
    return list(items)


def _local_positions(items: list[dict[str, Any]]) -> list[list[float]]:
    """[lon, lat, height] of the navigation items in order, the take-off starting on the
    ground under its position."""
    positions = []
    for item in items:
        if item["frame"] != mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT:
            continue
        lat, lon, altitude = item["params"][4:7]
        if item["command"] == mavlink.MAV_CMD_NAV_TAKEOFF:
            positions.append([lon, lat, 0.0])
        positions.append([lon, lat, altitude])
    return positions


def test_qgc_plan_follows_the_field_rules_and_keeps_the_safety_distance(
    client: TestClient, plan: dict[str, Any]
) -> None:
    response = _mission(client, plan["id"], format="qgc", trip=0)
    assert response.headers["content-type"].startswith("application/json")
    assert 'filename="plan-' in response.headers["content-disposition"]
    items = _check_qgc(response.json())
    depot = plan["job"]["depot"]
    home = response.json()["mission"]["plannedHomePosition"]
    assert home[:2] == pytest.approx([depot[1], depot[0]], abs=1e-7)
    assert home[2] == 0.0
    # Altitudes relative to the take-off point: the planner's heights AGL, unchanged.
    route_heights = [
        c[2]
        for f in plan["route"]["features"]
        if f["properties"]["kind"] == "leg" and f["properties"]["trip"] == 0
        for c in f["geometry"]["coordinates"]
    ]
    altitudes = [i["params"][6] for i in items if i["frame"] == 3]
    assert max(altitudes) <= max(route_heights) + 1e-6
    assert items[0]["params"][6] == pytest.approx(plan["job"].get("cruise", 60.0), abs=5)
    releases = [i for i in items if i["command"] == mavlink.MAV_CMD_DO_GRIPPER]
    customers = [f for f in plan["route"]["features"] if f["properties"]["kind"] == "customer"]
    assert len(releases) == len(customers) == 2
    assert all(r["params"][:2] == [1, mavlink.GRIPPER_ACTION_RELEASE] for r in releases)
    # The straight path through the mission's own positions keeps the safety distance.
    assert min_clearance_m(_local_positions(items), DOCUMENT) >= 5.0
    waypoints = int(response.headers["x-mission-waypoints"])
    assert waypoints == sum(1 for i in items if i["command"] == 16)
    assert float(response.headers["x-mission-max-deviation-m"]) <= 5.0
    assert float(response.headers["x-mission-min-clearance-m"]) >= 5.0
    assert response.headers["x-city-version"] == "1"


def test_mavlink_file_round_trips_through_pymavlink(
    client: TestClient, plan: dict[str, Any], tmp_path: Path
) -> None:
    text = _mission(client, plan["id"], format="mavlink", trip=0, payload_release="winch").text
    qgc = _mission(client, plan["id"], format="qgc", trip=0, payload_release="winch").json()
    path = tmp_path / "trip.waypoints"
    path.write_text(text)
    loader = mavwp.MAVWPLoader()
    count = loader.load(str(path))
    assert text.splitlines()[0] == "QGC WPL 110"
    items = qgc["mission"]["items"]
    assert count == len(items) + 1  # the home position is item 0
    home = loader.wp(0)
    assert (home.frame, home.command) == (mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_CMD_NAV_WAYPOINT)
    for index, item in enumerate(items, start=1):
        wp = loader.wp(index)
        assert wp.seq == index and wp.command == item["command"] and wp.frame == item["frame"]
        params = [wp.param1, wp.param2, wp.param3, wp.param4, wp.x, wp.y, wp.z]
        for ours, theirs in zip(item["params"], params, strict=True):
            if ours is None:
                assert math.isnan(theirs)
            else:
                assert theirs == pytest.approx(ours, abs=1e-8)
    winches = [loader.wp(i) for i in range(count) if loader.wp(i).command == 42600]
    assert len(winches) == 4  # lower and wind at each of the two customers
    lowered = [w.param3 for w in winches]
    assert lowered == pytest.approx([10.0, -10.0, 10.0, -10.0])
    hovers = [loader.wp(i - 1) for i in range(count) if loader.wp(i).command == 42600]
    assert all(h.z == pytest.approx(10.0) for h in hovers)


def test_kml_has_a_line_per_trip_relative_to_ground_and_a_placemark_per_stop(
    client: TestClient, plan: dict[str, Any]
) -> None:
    response = _mission(client, plan["id"], format="kml")
    assert response.headers["content-type"].startswith("application/vnd.google-earth.kml+xml")
    root = ElementTree.fromstring(response.content)
    assert root.tag == f"{KML}kml"
    folders = root.findall(f".//{KML}Folder")
    assert len(folders) == plan["summary"]["trips"]
    for folder in folders:
        lines = folder.findall(f".//{KML}LineString")
        assert len(lines) == 1
        assert lines[0].findtext(f"{KML}altitudeMode") == "relativeToGround"
        coordinates = [
            [float(v) for v in triple.split(",")]
            for triple in lines[0].findtext(f"{KML}coordinates", "").split()
        ]
        assert coordinates[0][2] == 0.0 and coordinates[-1][2] == 0.0
        assert min_clearance_m(coordinates, DOCUMENT) >= 5.0
        points = folder.findall(f".//{KML}Point")
        stops = [
            f
            for f in plan["route"]["features"]
            if f["geometry"]["type"] == "Point"
            and f["properties"]["trip"] == int(folder.findtext(f"{KML}name", "")[5:])
        ]
        assert len(points) == len(stops)
    descriptions = [p.findtext(f"{KML}description", "") for p in root.iter(f"{KML}Placemark")]
    assert any("parcel 2 kg" in d and "ETA" in d for d in descriptions)


def test_without_a_trip_qgc_answers_a_zip_of_one_plan_per_trip(
    client: TestClient, plan: dict[str, Any]
) -> None:
    response = _mission(client, plan["id"], format="qgc")
    assert response.headers["content-type"] == "application/zip"
    archive = zipfile.ZipFile(io.BytesIO(response.content))
    manifest = json.loads(archive.read("manifest.json"))
    assert len(manifest["trips"]) == plan["summary"]["trips"]
    for entry in manifest["trips"]:
        items = _check_qgc(json.loads(archive.read(entry["file"])))
        assert entry["items"] == len(items)
        assert entry["min_clearance_m"] >= 5.0 and entry["max_deviation_m"] <= 5.0


def test_mission_errors(client: TestClient, plan: dict[str, Any]) -> None:
    missing = client.get("/v1/plans/nope/mission")
    assert_problem(missing, 404, "plan_not_found")
    trip = client.get(f"/v1/plans/{plan['id']}/mission", params={"trip": 7})
    assert_problem(trip, 404, "trip_not_found")
    wide = client.get(f"/v1/plans/{plan['id']}/mission", params={"acceptance_radius_m": 6})
    body = assert_problem(wide, 422, "validation_error")
    assert body["errors"][0]["field"] == "acceptance_radius_m"
    unknown = client.get(f"/v1/plans/{plan['id']}/mission", params={"format": "gpx"})
    assert_problem(unknown, 422, "validation_error")


def test_a_plan_is_refused_once_a_new_building_stands_in_its_way(
    client: TestClient, plan: dict[str, Any]
) -> None:
    leg = next(f for f in plan["route"]["features"] if f["properties"]["kind"] == "leg")
    lon, lat, _ = leg["geometry"]["coordinates"][len(leg["geometry"]["coordinates"]) // 2]
    x, y = _to_local(lon, lat)
    blocked = grid_city(count=3, spacing_m=120, height=35)
    blocked["features"].append(
        {
            "type": "Feature",
            "id": "new-tower",
            "geometry": {"type": "Polygon", "coordinates": _square(x, y, 10.0)},
            "properties": {"height": 150.0},
        }
    )
    city_id = plan["job"]["city_id"]
    assert client.put(f"/v1/cities/{city_id}/buildings", json=blocked).status_code == 200
    response = client.get(f"/v1/plans/{plan['id']}/mission", params={"trip": 0})
    body = assert_problem(response, 409, "plan_outdated")
    assert body["errors"][0]["id"] == "new-tower"


def test_path_mission_lands_at_the_goal(client: TestClient, plan: dict[str, Any]) -> None:
    body = {
        "city_id": plan["job"]["city_id"],
        "vehicle_id": plan["job"]["vehicle_id"],
        "start": lonlat(-180, -180),
        "goal": lonlat(180, 180),
    }
    response = client.post("/v1/paths/mission", params={"format": "qgc"}, json=body)
    assert response.status_code == 200, response.text
    items = _check_qgc(response.json())
    assert not [i for i in items if i["command"] in (211, 42600)]
    assert min_clearance_m(_local_positions(items), DOCUMENT) >= 5.0
    refused = client.post(
        "/v1/paths/mission", json={**body, "goal": lonlat(0, 0)}, params={"format": "kml"}
    )
    assert_problem(refused, 422, "goal_in_safety_zone")


def _to_local(lon: float, lat: float) -> tuple[float, float]:
    from app.cities.projection import LocalProjection

    x, y = LocalProjection(*CENTER).to_local(np.array([lon]), np.array([lat]))
    return float(x[0]), float(y[0])


def _square(x: float, y: float, half_m: float) -> list[list[list[float]]]:
    corners = [(-1, -1), (1, -1), (1, 1), (-1, 1), (-1, -1)]
    return [[lonlat(x + sx * half_m, y + sy * half_m) for sx, sy in corners]]
