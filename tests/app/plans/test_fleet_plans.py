"""Fleet plans over the API: drones with shifts and depots, deliveries with windows, release
times and service times, stations with charging power and pads. Every answer is re-checked
by the independent checker (tests/support/dispatch_check.py) from the JSON alone."""

from __future__ import annotations

import copy
import dataclasses
from datetime import datetime, timedelta
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.cities.projection import LocalProjection
from app.demo import DEMO_CENTER, demo_buildings
from tests.app.helpers import assert_problem
from tests.app.jobs.helpers import wait_for_job
from tests.support.dispatch_check import FleetFacts, StationSpec, check_dispatch

DEPARTURE = datetime.fromisoformat("2026-12-15T09:00:00+02:00")
PROJECTION = LocalProjection(*DEMO_CENTER)
ASYNC = {"Prefer": "respond-async"}
STREETS_X = (-180.0, -90.0, 0.0, 90.0, 180.0)
STREETS_Y = (-135.0, -45.0, 45.0, 135.0)
"""Crossings of the demo city's streets: clear of every block."""


def _at(x: float, y: float) -> list[float]:
    lon, lat = PROJECTION.to_wgs84(np.array([x]), np.array([y]))
    return [round(float(lon[0]), 7), round(float(lat[0]), 7)]


def _clock(minutes: float) -> str:
    return (DEPARTURE + timedelta(minutes=minutes)).isoformat()


def _stations(power_w: float = 300.0, pads: int = 1) -> dict[str, Any]:
    spots = [(-180.0, 135.0), (180.0, -135.0)]
    return {
        "type": "FeatureCollection",
        "features": [
            {
                "type": "Feature",
                "id": f"s{k}",
                "geometry": {"type": "Point", "coordinates": _at(x, y)},
                "properties": {"charge_power_w": power_w, "pads": pads},
            }
            for k, (x, y) in enumerate(spots)
        ],
    }


@pytest.fixture
def city(client: TestClient) -> dict[str, Any]:
    city_id = client.post("/v1/cities", json={"name": "demo", "center": list(DEMO_CENTER)}).json()[
        "id"
    ]
    client.put(f"/v1/cities/{city_id}/buildings", json=demo_buildings())
    response = client.put(f"/v1/cities/{city_id}/charging-stations", json=_stations())
    assert response.status_code == 200, response.text
    vehicle = client.post("/v1/vehicles", json={"battery_wh": 30.0, "max_payload_kg": 3.0}).json()
    return {"city_id": city_id, "vehicle": vehicle}


def _deliveries(count: int) -> list[dict[str, Any]]:
    crossings = [(x, y) for y in STREETS_Y for x in STREETS_X if (x, y) != (0.0, -45.0)]
    out = []
    for k in range(count):
        x, y = crossings[(7 * k) % len(crossings)]
        out.append(
            {
                "id": f"p{k}",
                "location": _at(x, y),
                "payload_kg": 0.5 + 0.25 * (k % 5),
                "time_windows": [[_clock(10 * k), _clock(10 * k + 60)]],
                "service_s": 20,
                "release_time": _clock(5 * (k % 3)),
                "priority": k % 3,
            }
        )
    return out


def _fleet_job(city: dict[str, Any], **changes: Any) -> dict[str, Any]:
    job: dict[str, Any] = {
        "city_id": city["city_id"],
        "departure_time": DEPARTURE.isoformat(),
        "vehicles": [
            {"vehicle_id": city["vehicle"]["id"], "count": 2, "shift_end": _clock(240)},
            {
                "id": "small",
                "vehicle": {"battery_wh": 25.0, "max_payload_kg": 2.0},
                "max_trips": 3,
                "shift_start": _clock(15),
            },
        ],
        "depot": _at(0.0, -45.0),
        "deliveries": _deliveries(7),
        "options": {"reserve_wh": 3.0, "time_budget_s": 60},
    }
    job.update(changes)
    return job


def _facts(plan: dict[str, Any], job: dict[str, Any], city: dict[str, Any]) -> FleetFacts:
    default = client_profile = dict(city["vehicle"])
    profiles: dict[str, dict[str, Any]] = {}
    reserve: dict[str, float] = {}
    inline = {"small": {**default, "battery_wh": 25.0, "max_payload_kg": 2.0}}
    for drone in plan["drones"]:
        profiles[drone["id"]] = inline.get(drone["id"], client_profile)
        options_reserve = job["options"].get("reserve_wh")
        reserve[drone["id"]] = (
            0.15 * profiles[drone["id"]]["battery_wh"]
            if options_reserve is None
            else options_reserve
        )
    return FleetFacts(
        profiles=profiles,
        reserve_wh=reserve,
        depot_power_w=plan["fleet"]["depot_charge_power_w"],
        stations={"s0": StationSpec(300.0, None, 1), "s1": StationSpec(300.0, None, 1)},
        max_trips={"small": 3},
    )


def test_a_fleet_plan_keeps_every_window_release_shift_battery_and_pad(
    client: TestClient, city: dict[str, Any]
) -> None:
    job = _fleet_job(city)
    response = client.post("/v1/plans", json=job)
    assert response.status_code == 201, response.text
    plan = response.json()
    assert [d["id"] for d in plan["drones"]] == [
        f"{city['vehicle']['id']}-1",
        f"{city['vehicle']['id']}-2",
        "small",
    ]
    assert plan["fleet"]["departure_time"] == DEPARTURE.isoformat()
    assert plan["fleet"]["drones"] == 3
    check_dispatch(job, plan, PROJECTION, _facts(plan, job, city))
    assert plan["summary"]["served"] >= 5
    assert plan["fleet"]["trips"] == plan["summary"]["trips"]
    assert plan["summary"]["charging_stops"] >= 1
    _the_checker_can_fail(job, plan, _facts(plan, job, city))
    # Read back unchanged.
    again = client.get(f"/v1/plans/{plan['id']}").json()
    assert again["drones"] == plan["drones"] and again["fleet"] == plan["fleet"]
    # The mission and the view read fleet routes as any other.
    last = plan["drones"][-1]["trips"][-1]["trip"]
    mission = client.get(f"/v1/plans/{plan['id']}/mission?format=qgc&trip={last}")
    assert mission.status_code == 200, mission.text
    assert client.get(f"/v1/plans/{plan['id']}/view").status_code == 200


def _the_checker_can_fail(job: dict[str, Any], plan: dict[str, Any], facts: FleetFacts) -> None:
    """The checker refuses a late hand-over, a payload that is not the parcels', a crowded
    pad and a trip beyond the shift."""
    late = copy.deepcopy(plan)
    stops = [s for d in late["drones"] for t in d["trips"] for s in t["stops"]]
    stop = next(s for s in stops if s["kind"] == "customer")
    delivery = next(d for d in job["deliveries"] if d["id"] == stop["id"])
    end = datetime.fromisoformat(delivery["time_windows"][0][1])
    stop["departure"] = (end + timedelta(seconds=30 + delivery["service_s"])).isoformat()
    with pytest.raises(AssertionError):
        check_dispatch(job, late, PROJECTION, facts)
    heavy = copy.deepcopy(plan)
    leg = next(f for f in heavy["route"]["features"] if f["properties"]["kind"] == "leg")
    leg["properties"]["payload_kg"] += 0.5
    with pytest.raises(AssertionError):
        check_dispatch(job, heavy, PROJECTION, facts)
    crowded = dataclasses.replace(
        facts, stations={k: dataclasses.replace(v, pads=0) for k, v in facts.stations.items()}
    )
    with pytest.raises(AssertionError, match="pad"):
        check_dispatch(job, plan, PROJECTION, crowded)
    short = copy.deepcopy(plan)
    for drone in short["drones"]:
        drone["shift_end"] = drone["shift_start"]
    with pytest.raises(AssertionError, match="shift"):
        check_dispatch(job, short, PROJECTION, facts)


def test_a_window_nobody_can_meet_is_unserved_and_the_rest_is_planned(
    client: TestClient, city: dict[str, Any]
) -> None:
    deliveries = _deliveries(3)
    # Ready an hour after departure, but its window closes 30 minutes in.
    deliveries[0]["release_time"] = _clock(60)
    deliveries[0]["time_windows"] = [[_clock(0), _clock(30)]]
    # Ready only after every shift has ended.
    deliveries[1]["time_windows"] = None
    deliveries[1]["release_time"] = _clock(300)
    job = _fleet_job(city, deliveries=deliveries)
    job["vehicles"] = [job["vehicles"][0]]
    response = client.post("/v1/plans", json=job)
    assert response.status_code == 201, response.text
    plan = response.json()
    reasons = {u["id"]: u["reason"] for u in plan["unserved"]}
    assert reasons == {"p0": "time_window", "p1": "release_after_shift"}
    assert plan["status"] == "partial"
    check_dispatch(job, plan, PROJECTION, _facts(plan, job, city))


def test_one_vehicle_with_windows_is_a_fleet_of_one(
    client: TestClient, city: dict[str, Any]
) -> None:
    job = {
        "city_id": city["city_id"],
        "vehicle_id": city["vehicle"]["id"],
        "departure_time": DEPARTURE.isoformat(),
        "depot": _at(0.0, -45.0),
        "deliveries": _deliveries(2),
    }
    response = client.post("/v1/plans", json=job)
    assert response.status_code == 201, response.text
    plan = response.json()
    assert [d["id"] for d in plan["drones"]] == [f"{city['vehicle']['id']}-1"]
    assert plan["vehicle_id"] == city["vehicle"]["id"]
    job["options"] = {}
    check_dispatch(job, plan, PROJECTION, _facts(plan, job, city))


def test_a_plan_without_a_fleet_answers_as_before(client: TestClient, city: dict[str, Any]) -> None:
    job = {
        "city_id": city["city_id"],
        "vehicle_id": city["vehicle"]["id"],
        "depot": _at(0.0, -45.0),
        "deliveries": [{"id": "a", "location": _at(90.0, 45.0), "payload_kg": 1.0}],
    }
    plan = client.post("/v1/plans", json=job).json()
    assert plan["status"] == "complete"
    assert "fleet" not in plan and "drones" not in plan
    stops = [f for f in plan["route"]["features"] if f["properties"]["kind"] != "leg"]
    assert all(s["properties"]["energy_since_charge_wh"] <= 30.0 * 0.85 for s in stops)


def _bad(client: TestClient, job: dict[str, Any], code: str) -> dict[str, Any]:
    response = client.post("/v1/plans", json=job)
    assert response.status_code == 422, response.text
    body: dict[str, Any] = response.json()
    assert body["code"] == code, body
    return body


def test_bad_fleet_input_is_refused_naming_the_item(
    client: TestClient, city: dict[str, Any]
) -> None:
    backwards = _fleet_job(city, deliveries=_deliveries(2))
    backwards["deliveries"][1]["time_windows"] = [[_clock(50), _clock(40)]]
    body = _bad(client, backwards, "invalid_schedule")
    assert body["errors"][0]["field"] == "deliveries[1].time_windows[0]"
    assert body["errors"][0]["reason"] == "window_ends_before_start"
    assert body["errors"][0]["id"] == "p1"

    outside = _fleet_job(city, deliveries=_deliveries(2))
    outside["deliveries"][0]["time_windows"] = [[_clock(600), _clock(700)]]
    outside["vehicles"] = [outside["vehicles"][0]]
    body = _bad(client, outside, "invalid_schedule")
    assert [e["reason"] for e in body["errors"]] == ["window_outside_shifts"]

    heavy = _fleet_job(city, deliveries=_deliveries(2))
    heavy["deliveries"][1]["payload_kg"] = 3.5
    body = _bad(client, heavy, "payload_exceeds_fleet")
    assert body["errors"][0]["id"] == "p1"

    twice = _fleet_job(city)
    twice["vehicles"].append({"id": "small", "vehicle": {}})
    body = _bad(client, twice, "duplicate_drone_id")
    assert body["errors"][0]["id"] == "small" and body["errors"][0]["index"] == 2

    shift = _fleet_job(city)
    shift["vehicles"][0]["shift_start"] = _clock(100)
    shift["vehicles"][0]["shift_end"] = _clock(50)
    body = _bad(client, shift, "invalid_schedule")
    assert body["errors"][0]["field"] == "vehicles[0].shift_end"
    # A shift ending before departure_time, its default start.
    shift["vehicles"][0]["shift_start"] = None
    shift["vehicles"][0]["shift_end"] = _clock(-30)
    body = _bad(client, shift, "invalid_schedule")
    assert body["errors"][0]["reason"] == "shift_ends_before_start"

    none = _fleet_job(city)
    none["vehicles"][0]["count"] = 0
    body = _bad(client, none, "validation_error")
    assert any("count" in str(e.get("field")) for e in body["errors"])

    both = _fleet_job(city, vehicle_id=city["vehicle"]["id"])
    _bad(client, both, "validation_error")

    naive = _fleet_job(city, departure_time="2026-12-15T09:00:00")
    _bad(client, naive, "validation_error")


def test_stations_store_power_swap_and_pads(client: TestClient, city: dict[str, Any]) -> None:
    stations = _stations(power_w=750.0, pads=3)
    stations["features"][1]["properties"] = {"swap_s": 90}
    response = client.put(f"/v1/cities/{city['city_id']}/charging-stations", json=stations)
    assert response.status_code == 200, response.text
    listed = client.get(f"/v1/cities/{city['city_id']}/charging-stations").json()["features"]
    assert [f["properties"] for f in listed] == [
        {"id": "s0", "name": None, "charge_power_w": 750.0, "swap_s": None, "pads": 3},
        {"id": "s1", "name": None, "charge_power_w": None, "swap_s": 90.0, "pads": 1},
    ]
    stations["features"][0]["properties"] = {"charge_power_w": 500, "swap_s": 60}
    stations["features"][1]["properties"] = {"pads": 0}
    response = client.put(f"/v1/cities/{city['city_id']}/charging-stations", json=stations)
    assert_problem(response, 422, "invalid_features")
    reasons = [e["reason"] for e in response.json()["errors"]]
    assert reasons == ["power_and_swap", "invalid_pads"]


def test_an_asynchronous_fleet_plan_is_checked_at_once_and_planned_by_a_worker(
    client: TestClient, city: dict[str, Any]
) -> None:
    bad = _fleet_job(city, deliveries=_deliveries(2))
    bad["deliveries"][0]["time_windows"] = [[_clock(50), _clock(40)]]
    refused = client.post("/v1/plans", json=bad, headers=ASYNC)
    assert_problem(refused, 422, "invalid_schedule")
    job = _fleet_job(city, deliveries=_deliveries(3))
    accepted = client.post("/v1/plans", json=job, headers=ASYNC)
    assert accepted.status_code == 202, accepted.text
    done = wait_for_job(client, accepted.json()["id"])
    assert done["status"] == "succeeded", done
    plan = client.get(done["plan_url"]).json()
    check_dispatch(job, plan, PROJECTION, _facts(plan, job, city))


def test_max_trips_bounds_a_drone_and_vehicles_minimises_the_fleet(
    client: TestClient, city: dict[str, Any]
) -> None:
    deliveries = _deliveries(3)
    for delivery in deliveries:
        delivery.update(payload_kg=2.0, time_windows=None, release_time=None, priority=0)
    job = _fleet_job(city, deliveries=deliveries)
    job["vehicles"] = [{"id": "one", "vehicle_id": city["vehicle"]["id"], "max_trips": 1}]
    plan = client.post("/v1/plans", json=job).json()
    assert [u["reason"] for u in plan["unserved"]] == ["no_vehicle_fits"] * 2
    assert len(plan["drones"][0]["trips"]) == 1
    facts = _facts(plan, job, city)
    facts.max_trips = {"one": 1}
    check_dispatch(job, plan, PROJECTION, facts)

    for delivery in deliveries:
        delivery["payload_kg"] = 0.5
    job["vehicles"] = [{"vehicle_id": city["vehicle"]["id"], "count": 3}]
    job["options"]["objective"] = "vehicles"
    plan = client.post("/v1/plans", json=job).json()
    assert plan["status"] == "complete", plan["unserved"]
    assert plan["fleet"]["drones"] == 3 and plan["fleet"]["drones_used"] == 1
    assert plan["fleet"]["objective"] == "vehicles"
    check_dispatch(job, plan, PROJECTION, _facts(plan, job, city))
