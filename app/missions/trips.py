"""A stored route (the plan's FeatureCollection) read back as trips: the legs' positions and
the stops in order, as the mission needs them."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from app.cities.projection import LocalProjection
from core import FloatArray, MissionStop, MissionStopKind


@dataclass(frozen=True)
class TripStop:
    """A stop as a person reads it: `arrival_s` after the trip's take-off, the parcel handed
    over there (customers only)."""

    kind: MissionStopKind
    id: str
    lon: float
    lat: float
    arrival_s: float | None = None
    parcel_kg: float | None = None

    @property
    def mission_stop(self) -> MissionStop:
        return MissionStop(self.kind, self.id)


@dataclass(frozen=True)
class RouteTrip:
    """`legs[k]` ((N, 3) lon, lat, height m AGL) flies from `stops[k]` to `stops[k + 1]`."""

    number: int
    stops: tuple[TripStop, ...]
    legs: tuple[FloatArray, ...]

    def local_legs(self, projection: LocalProjection) -> list[FloatArray]:
        result = []
        for leg in self.legs:
            x, y = projection.to_local(leg[:, 0], leg[:, 1])
            result.append(np.column_stack([x, y, leg[:, 2]]))
        return result


def route_trips(route: dict[str, Any], parcels_kg: dict[str, float]) -> list[RouteTrip]:
    """The trips of a plan's route, in trip order; `parcels_kg` maps delivery ids to masses."""
    legs: dict[int, dict[int, FloatArray]] = {}
    stops: dict[int, dict[int, TripStop]] = {}
    for feature in route["features"]:
        properties = feature["properties"]
        trip = int(properties["trip"])
        if properties["kind"] == "leg":
            coordinates = np.asarray(feature["geometry"]["coordinates"], dtype=float)
            legs.setdefault(trip, {})[int(properties["leg"])] = coordinates
            continue
        kind = MissionStopKind(properties["kind"])
        lon, lat = feature["geometry"]["coordinates"][:2]
        stops.setdefault(trip, {})[int(properties["stop"])] = TripStop(
            kind=kind,
            id=str(properties["id"]),
            lon=float(lon),
            lat=float(lat),
            arrival_s=float(properties["arrival_s"]),
            parcel_kg=parcels_kg.get(properties["id"])
            if kind is MissionStopKind.CUSTOMER
            else None,
        )
    return [
        RouteTrip(
            number=trip,
            stops=tuple(stops[trip][k] for k in sorted(stops[trip])),
            legs=tuple(legs[trip][k] for k in sorted(legs[trip])),
        )
        for trip in sorted(stops)
    ]


def path_trip(coordinates: list[list[float]]) -> RouteTrip:
    """A single path (POST /v1/paths) as a trip of one leg from `start` to `goal`."""
    positions = np.asarray(coordinates, dtype=float)
    first, last = positions[0], positions[-1]
    return RouteTrip(
        number=0,
        stops=(
            TripStop(MissionStopKind.START, "start", float(first[0]), float(first[1]), 0.0),
            TripStop(MissionStopKind.GOAL, "goal", float(last[0]), float(last[1])),
        ),
        legs=(positions,),
    )
