"""QGroundControl `.plan` (JSON): fileType Plan, mission version 2, SimpleItems only.

Rules a loader checks (and the tests check): `fileType` "Plan", `version` 1, `mission.version`
2, `plannedHomePosition` [lat, lon, altitude AMSL], every item `type` "SimpleItem" with
`command`, `frame`, seven `params` (NaN written as null), `autoContinue` and `doJumpId`
numbered from 1; navigation items in frame 3 (relative altitude) also give `Altitude` and
`AltitudeMode` 1 (relative), as QGroundControl writes them.
"""

from __future__ import annotations

import json
import math
from typing import Any

from pymavlink.dialects.v20 import common as mavlink

from app.missions.commands import MavlinkItem

GROUND_STATION = "uav-route-planner"
ALTITUDE_MODE_RELATIVE = 1


def plan_document(
    items: list[MavlinkItem],
    home: tuple[float, float],
    home_altitude_m: float,
    vertical_takeoff: bool,
    cruise_speed_mps: float,
) -> dict[str, Any]:
    return {
        "fileType": "Plan",
        "version": 1,
        "groundStation": GROUND_STATION,
        "mission": {
            "version": 2,
            "firmwareType": mavlink.MAV_AUTOPILOT_GENERIC,
            "vehicleType": mavlink.MAV_TYPE_QUADROTOR
            if vertical_takeoff
            else mavlink.MAV_TYPE_FIXED_WING,
            "cruiseSpeed": cruise_speed_mps,
            "hoverSpeed": cruise_speed_mps,
            "globalPlanAltitudeMode": ALTITUDE_MODE_RELATIVE,
            "plannedHomePosition": [home[0], home[1], home_altitude_m],
            "items": [_simple_item(item, number) for number, item in enumerate(items, start=1)],
        },
        "geoFence": {"circles": [], "polygons": [], "version": 2},
        "rallyPoints": {"points": [], "version": 2},
    }


def plan_text(document: dict[str, Any]) -> str:
    return json.dumps(document, indent=2, allow_nan=False) + "\n"


def _simple_item(item: MavlinkItem, number: int) -> dict[str, Any]:
    simple: dict[str, Any] = {
        "type": "SimpleItem",
        "autoContinue": True,
        "command": item.command,
        "doJumpId": number,
        "frame": item.frame,
        "params": [None if math.isnan(value) else value for value in item.params],
    }
    if item.is_navigation:
        simple["Altitude"] = item.params[6]
        simple["AltitudeMode"] = ALTITUDE_MODE_RELATIVE
        simple["AMSLAltAboveTerrain"] = None
    return simple
