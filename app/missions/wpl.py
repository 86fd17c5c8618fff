"""The MAVLink plain-text mission file, `QGC WPL 110`.

One line per item, tab separated: index, current, frame, command, params 1-4, latitude,
longitude, altitude, autocontinue. Line 0 is the home position (frame 0, global: altitude
AMSL); the mission's items follow from index 1, in frame 3 (altitude relative to home) or 2
(commands without a position).
"""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink

from app.missions.commands import MavlinkItem

HEADER = "QGC WPL 110"


def wpl_text(items: list[MavlinkItem], home: tuple[float, float], home_altitude_m: float) -> str:
    home_item = MavlinkItem(
        mavlink.MAV_CMD_NAV_WAYPOINT,
        mavlink.MAV_FRAME_GLOBAL,
        (0.0, 0.0, 0.0, 0.0, home[0], home[1], home_altitude_m),
    )
    lines = [HEADER, _line(0, home_item, current=True)]
    lines.extend(_line(index, item) for index, item in enumerate(items, start=1))
    return "\n".join(lines) + "\n"


def _line(index: int, item: MavlinkItem, current: bool = False) -> str:
    fields = [str(index), "1" if current else "0", str(item.frame), str(item.command)]
    fields.extend(_number(value) for value in item.params)
    fields.append("1")
    return "\t".join(fields)


def _number(value: float) -> str:
    if value != value:  # NaN: the autopilot's own choice
        return "nan"
    text = f"{value:.8f}".rstrip("0").rstrip(".")
    return text if text not in ("", "-0") else "0"
