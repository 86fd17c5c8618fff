"""Every figure of a plan is true: recomputed from the returned GeoJSON alone (the positions
projected with the city's projection, eq. 2 written out here, the vehicle as stored), each
leg's payload, length, energy and duration are what is reported, and every total and
running figure is the sum of the rounded legs (README, "Figures")."""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
from fastapi.testclient import TestClient

from app.cities.projection import LocalProjection

GRAVITY_MPS2 = 9.80665
DECIMALS = {"length_m": 2, "energy_wh": 3, "duration_s": 2, "payload_kg": 3}


def _demo_city(client: TestClient) -> str:
    from app.demo import DEMO_CENTER, demo_buildings, demo_stations

    city_id: str = client.post(
        "/v1/cities", json={"name": "demo", "center": list(DEMO_CENTER)}
    ).json()["id"]
    client.put(f"/v1/cities/{city_id}/buildings", json=demo_buildings())
    client.put(f"/v1/cities/{city_id}/charging-stations", json=demo_stations())
    return city_id


def _energy_wh(local: np.ndarray, vehicle: dict[str, Any], payload_kg: float) -> float:
    """Eq. 2 (corrected, README) on the polyline, written independently of core.energy."""
    weight_n = (vehicle["empty_mass_kg"] + vehicle["battery_mass_kg"] + payload_kg) * GRAVITY_MPS2
    eta = vehicle["efficiency"]
    steps = np.diff(local, axis=0)
    ds = np.linalg.norm(steps, axis=1)
    dz = steps[:, 2]
    joules = (
        weight_n * ds / (vehicle["lift_to_drag"] * eta)
        + weight_n * np.maximum(dz, 0.0) / eta
        - vehicle["descent_recovery"] * weight_n * np.maximum(-dz, 0.0) * eta
    )
    return float(np.sum(joules)) / 3600.0


def _walk_numbers(value: Any) -> list[float]:
    if isinstance(value, float):
        return [value]
    if isinstance(value, dict):
        return [n for v in value.values() for n in _walk_numbers(v)]
    if isinstance(value, list):
        return [n for v in value for n in _walk_numbers(v)]
    return []


def test_every_figure_recomputes_from_the_returned_geojson(client: TestClient) -> None:
    city_id = _demo_city(client)
    vehicle = client.post("/v1/vehicles", json={"battery_wh": 40.0}).json()
    parcels = {"p1": 2.0004, "p2": 1.2345, "p3": 1.5, "p4": 0.25}
    locations = {
        "p1": [24.939211, 60.171112],
        "p2": [24.942795, 60.170304],
        "p3": [24.934797, 60.171103],
        "p4": [24.9400, 60.1685],
    }
    job = {
        "city_id": city_id,
        "vehicle_id": vehicle["id"],
        "depot": [24.933537, 60.16788],
        "deliveries": [
            {"id": k, "location": locations[k], "payload_kg": m} for k, m in parcels.items()
        ],
    }
    response = client.post("/v1/plans", json=job)
    assert response.status_code == 201, response.text
    assert "-0.0" not in response.text
    plan = response.json()
    assert plan["status"] == "complete" and plan["summary"]["charging_stops"] >= 1

    center = client.get(f"/v1/cities/{city_id}").json()["center"]
    projection = LocalProjection(*center)
    grams = {k: round(m, 3) for k, m in parcels.items()}
    features = plan["route"]["features"]
    legs = [f for f in features if f["properties"]["kind"] == "leg"]
    stops = [f for f in features if f["geometry"]["type"] == "Point"]
    for leg in legs:
        props = leg["properties"]
        for name, decimals in DECIMALS.items():
            assert round(props[name], decimals) == props[name], (name, props[name])
        trip_stops = sorted(
            (s["properties"] for s in stops if s["properties"]["trip"] == props["trip"]),
            key=lambda s: s["stop"],
        )
        ahead = trip_stops[props["leg"] + 1 :]
        load = math.fsum(grams[s["id"]] for s in ahead if s["kind"] == "customer")
        assert props["payload_kg"] == round(load, 3), "the load while this leg is flown"
        positions = np.asarray(leg["geometry"]["coordinates"], dtype=float)
        assert np.all(np.round(positions[:, :2], 7) == positions[:, :2])
        assert np.all(np.round(positions[:, 2], 2) == positions[:, 2])
        x, y = projection.to_local(positions[:, 0], positions[:, 1])
        local = np.column_stack([x, y, positions[:, 2]])
        length_m = float(np.sum(np.linalg.norm(np.diff(local, axis=0), axis=1)))
        assert abs(length_m - props["length_m"]) <= 0.005 + 1e-9
        assert abs(length_m / vehicle["cruise_speed_mps"] - props["duration_s"]) <= 0.005 + 1e-9
        energy_wh = _energy_wh(local, vehicle, props["payload_kg"])
        assert abs(energy_wh - props["energy_wh"]) <= 0.0005 + 1e-9, (energy_wh, props)

    summary = plan["summary"]
    assert summary["total_energy_wh"] == round(sum(f["properties"]["energy_wh"] for f in legs), 3)
    assert summary["total_distance_m"] == round(sum(f["properties"]["length_m"] for f in legs), 2)
    assert summary["total_duration_s"] == round(sum(f["properties"]["duration_s"] for f in legs), 2)
    by_trip: dict[int, list[dict[str, Any]]] = {}
    for leg in legs:
        by_trip.setdefault(leg["properties"]["trip"], []).append(leg["properties"])
    for trip, trip_legs in by_trip.items():
        trip_stops = sorted(
            (s["properties"] for s in stops if s["properties"]["trip"] == trip),
            key=lambda s: s["stop"],
        )
        since_charge = clock = 0.0
        for k, stop in enumerate(trip_stops[1:]):
            since_charge = round(since_charge + trip_legs[k]["energy_wh"], 3)
            clock = round(clock + trip_legs[k]["duration_s"], 2)
            assert stop["energy_since_charge_wh"] == since_charge
            assert stop["arrival_s"] == clock
            assert since_charge <= vehicle["battery_wh"]
            if stop["kind"] != "customer":
                since_charge = 0.0
        assert trip_stops[-1]["payload_on_board_kg"] == 0.0
    assert not any(n == 0 and math.copysign(1.0, n) < 0 for n in _walk_numbers(plan)), "-0.0"


def test_a_full_load_is_the_vehicle_capacity_exactly(client: TestClient) -> None:
    """1.06 + 2.99 + 0.95 kg is 5.000000000000001 in floating point: the service says 5.0."""
    assert 1.06 + 2.99 + 0.95 != 5.0
    city_id = _demo_city(client)
    job = {
        "city_id": city_id,
        "vehicle": {"max_payload_kg": 5.0},
        "depot": [24.933537, 60.16788],
        "deliveries": [
            {"id": "a", "location": [24.939211, 60.171112], "payload_kg": 1.06},
            {"id": "b", "location": [24.942795, 60.170304], "payload_kg": 2.99},
            {"id": "c", "location": [24.934797, 60.171103], "payload_kg": 0.95},
        ],
        "options": {"use_charging_stations": False},
    }
    plan = client.post("/v1/plans", json=job).json()
    assert plan["status"] == "complete" and plan["summary"]["trips"] == 1
    features = plan["route"]["features"]
    points = [f["properties"] for f in features if f["properties"]["kind"] != "leg"]
    assert points[0]["payload_on_board_kg"] == 5.0
    assert points[-1]["payload_on_board_kg"] == 0.0
    assert json.dumps(plan).count("00000000") == 0
