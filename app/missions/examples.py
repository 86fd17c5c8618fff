"""Examples of mission files, for the OpenAPI document (one short trip in the demo city)."""

from __future__ import annotations

from typing import Any

QGC_PLAN: dict[str, Any] = {
    "fileType": "Plan",
    "version": 1,
    "groundStation": "uav-route-planner",
    "geoFence": {"circles": [], "polygons": [], "version": 2},
    "rallyPoints": {"points": [], "version": 2},
    "mission": {
        "version": 2,
        "firmwareType": 12,
        "vehicleType": 2,
        "cruiseSpeed": 15.0,
        "hoverSpeed": 15.0,
        "plannedHomePosition": [60.16788, 24.933537, 0.0],
        "items": [
            {
                "type": "SimpleItem",
                "doJumpId": 1,
                "command": 22,
                "frame": 3,
                "autoContinue": True,
                "params": [0, 0, 0, None, 60.16788, 24.933537, 60.0],
                "Altitude": 60.0,
                "AltitudeMode": 1,
                "AMSLAltAboveTerrain": None,
            },
            {
                "type": "SimpleItem",
                "doJumpId": 2,
                "command": 21,
                "frame": 3,
                "autoContinue": True,
                "params": [0, 0, 0, None, 60.171112, 24.939211, 0.0],
                "Altitude": 0.0,
                "AltitudeMode": 1,
                "AMSLAltAboveTerrain": None,
            },
        ],
    },
}

MAVLINK_WPL = (
    "QGC WPL 110\n"
    "0\t1\t0\t16\t0\t0\t0\t0\t60.1678800\t24.9335370\t0.00\t1\n"
    "1\t0\t3\t22\t0\t0\t0\t0\t60.1678800\t24.9335370\t60.00\t1\n"
    "2\t0\t3\t21\t0\t0\t0\t0\t60.1711120\t24.9392110\t0.00\t1\n"
)

KML = (
    '<?xml version="1.0" encoding="UTF-8"?>\n'
    '<kml xmlns="http://www.opengis.net/kml/2.2"><Document><name>trip 0</name>'
    "<Placemark><name>trip 0</name><LineString><altitudeMode>relativeToGround</altitudeMode>"
    "<coordinates>24.933537,60.16788,60 24.939211,60.171112,60</coordinates></LineString>"
    "</Placemark></Document></kml>\n"
)

ZIP = "(binary: a zip of one mission file per trip and manifest.json)"
