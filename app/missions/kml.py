"""KML of missions: a Folder per trip with the waypoint path as a LineString (altitudeMode
relativeToGround: the planner's heights are above the ground) and a Placemark per stop with its
ETA and parcel."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import simplekml

from app.cities.projection import LocalProjection
from app.missions.trips import RouteTrip
from app.paths.geometry import DEGREE_DECIMALS, HEIGHT_DECIMALS
from core import Mission

LINE_COLOURS = ("ff0078ff", "ff00c800", "ffc800c8", "ff00c8c8", "ffc86400")
"""aabbggrr, cycled over trips."""


@dataclass(frozen=True)
class KmlTrip:
    trip: RouteTrip
    mission: Mission


def kml_text(title: str, trips: list[KmlTrip], projection: LocalProjection) -> str:
    document = simplekml.Kml(name=title)
    document.document.description = (
        "Heights are metres above the ground (relativeToGround); the line joins the mission's "
        "waypoints, which the autopilot flies straight."
    )
    for entry in trips:
        folder = document.newfolder(name=f"Trip {entry.trip.number}")
        waypoints = np.vstack([leg.waypoints for leg in entry.mission.legs])
        lon, lat = projection.to_wgs84(waypoints[:, 0], waypoints[:, 1])
        line = folder.newlinestring(
            name=f"Trip {entry.trip.number}: {entry.mission.waypoint_count} waypoints",
            coords=[
                (
                    round(float(a), DEGREE_DECIMALS),
                    round(float(b), DEGREE_DECIMALS),
                    round(float(max(h, 0.0)), HEIGHT_DECIMALS),
                )
                for a, b, h in zip(lon, lat, waypoints[:, 2], strict=True)
            ],
        )
        line.altitudemode = simplekml.AltitudeMode.relativetoground
        line.style.linestyle.color = LINE_COLOURS[entry.trip.number % len(LINE_COLOURS)]
        line.style.linestyle.width = 3
        for number, stop in enumerate(entry.trip.stops):
            point = folder.newpoint(name=stop.id, coords=[(stop.lon, stop.lat, 0.0)])
            point.altitudemode = simplekml.AltitudeMode.relativetoground
            details = [f"stop {number}: {stop.kind.value}"]
            if stop.arrival_s is not None:
                details.append(f"ETA {stop.arrival_s:.0f} s after take-off")
            if stop.parcel_kg is not None:
                details.append(f"parcel {stop.parcel_kg:g} kg")
            point.description = "; ".join(details)
    text: str = document.kml()
    return text
