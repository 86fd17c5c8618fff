"""Examples of vehicle bodies, for the OpenAPI document."""

from __future__ import annotations

from typing import Any

VEHICLE_CREATE: dict[str, Any] = {
    "name": "Demo drone",
    "battery_wh": 1500.0,
    "max_payload_kg": 5.0,
    "cruise_speed_mps": 15.0,
    "vertical_takeoff": True,
}

VEHICLE_OUT: dict[str, Any] = {
    "empty_mass_kg": 7.0,
    "battery_mass_kg": 3.0,
    "max_payload_kg": 5.0,
    "battery_wh": 1500.0,
    "cruise_speed_mps": 15.0,
    "lift_to_drag": 3.0,
    "efficiency": 0.7,
    "min_turn_radius_m": 10.0,
    "min_vertical_radius_m": 10.0,
    "max_climb_deg": 30.0,
    "max_descent_deg": 30.0,
    "descent_recovery": 0.0,
    "vertical_takeoff": True,
    "name": "Demo drone",
    "id": "01a277896791341a3ccc130eed6612b7",
    "created_at": "2026-12-15T02:30:23.377124Z",
}
