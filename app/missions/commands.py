"""Mission items as MAVLink commands (ids from pymavlink), in WGS84 with altitudes relative to
the take-off point (MAV_FRAME_GLOBAL_RELATIVE_ALT).

The planner's heights are above the ground and its world is flat, so a height above the ground
is the height above the take-off point: the numbers are written unchanged. Where the ground
under a stop is higher or lower than at the take-off point, the vehicle would fly that much
lower or higher above it; the service knows no terrain, so such a mission must be corrected
(or flown with terrain following) by the operator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from app.cities.projection import LocalProjection
from app.paths.geometry import DEGREE_DECIMALS, HEIGHT_DECIMALS
from core import WINCH_RATE_MPS, ItemKind, Mission, MissionItem

GRIPPER_INSTANCE = 1
WINCH_INSTANCE = 1

NAVIGATION_FRAME: int = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT
"""Frame 3: latitude, longitude, altitude relative to the home (take-off) position."""
COMMAND_FRAME: int = mavlink.MAV_FRAME_MISSION
"""Frame 2: a command without a position (gripper, winch)."""


@dataclass(frozen=True)
class MavlinkItem:
    """One mission item as MISSION_ITEM carries it: params 1-4, then latitude, longitude and
    altitude (params 5-7). NaN means "the autopilot's own choice" (yaw)."""

    command: int
    frame: int
    params: tuple[float, float, float, float, float, float, float]

    @property
    def is_navigation(self) -> bool:
        return self.frame == NAVIGATION_FRAME


def mavlink_items(mission: Mission, projection: LocalProjection) -> list[MavlinkItem]:
    """The mission's items in order (the home position is not one of them)."""
    xs = np.array([item.x_m for item in mission.items])
    ys = np.array([item.y_m for item in mission.items])
    lon, lat = projection.to_wgs84(xs, ys) if len(xs) else (xs, ys)
    return [
        _command(item, round(float(la), DEGREE_DECIMALS), round(float(lo), DEGREE_DECIMALS))
        for item, lo, la in zip(mission.items, lon, lat, strict=True)
    ]


def home_position(mission: Mission, projection: LocalProjection) -> tuple[float, float]:
    """(latitude, longitude) of the take-off point."""
    lon, lat = projection.to_wgs84(np.array([mission.home_x_m]), np.array([mission.home_y_m]))
    return round(float(lat[0]), DEGREE_DECIMALS), round(float(lon[0]), DEGREE_DECIMALS)


def _command(item: MissionItem, lat: float, lon: float) -> MavlinkItem:
    altitude = round(max(item.z_m, 0.0), HEIGHT_DECIMALS)
    nan = math.nan
    if item.kind is ItemKind.TAKEOFF:
        return MavlinkItem(
            mavlink.MAV_CMD_NAV_TAKEOFF, NAVIGATION_FRAME, (0.0, 0.0, 0.0, nan, lat, lon, altitude)
        )
    if item.kind is ItemKind.WAYPOINT:
        return MavlinkItem(
            mavlink.MAV_CMD_NAV_WAYPOINT,
            NAVIGATION_FRAME,
            (item.hold_s, item.acceptance_radius_m, 0.0, nan, lat, lon, altitude),
        )
    if item.kind is ItemKind.LAND:
        return MavlinkItem(
            mavlink.MAV_CMD_NAV_LAND, NAVIGATION_FRAME, (0.0, 0.0, 0.0, nan, lat, lon, 0.0)
        )
    if item.kind is ItemKind.RELEASE and item.line_m == 0.0:
        return MavlinkItem(
            mavlink.MAV_CMD_DO_GRIPPER,
            COMMAND_FRAME,
            (GRIPPER_INSTANCE, mavlink.GRIPPER_ACTION_RELEASE, 0.0, 0.0, 0.0, 0.0, 0.0),
        )
    # The winch: RELEASE lowers the line by line_m, WIND reels it in (a negative length).
    length_m = item.line_m if item.kind is ItemKind.RELEASE else -item.line_m
    return MavlinkItem(
        mavlink.MAV_CMD_DO_WINCH,
        COMMAND_FRAME,
        (
            WINCH_INSTANCE,
            mavlink.WINCH_RELATIVE_LENGTH_CONTROL,
            round(length_m, HEIGHT_DECIMALS),
            WINCH_RATE_MPS,
            0.0,
            0.0,
            0.0,
        ),
    )
