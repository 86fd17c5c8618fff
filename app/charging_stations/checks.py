"""Charging stations are checked like buildings: a station outside the city's coverage, or
inside a building's safety zone, is refused at upload (at PLANNER_DEFAULT_SAFETY_DISTANCE_M) and
left out of a plan (at the plan's own safety distance, against the coverage of the day), which
lists it in `excluded_stations`: a plan never silently flies to a station it must not use."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from sqlalchemy.orm import Session

from app.cities.buildings import BuildingService
from app.cities.cache import CityModel
from app.cities.coverage import planning_coverage
from app.cities.service import CityService
from app.errors import ErrorItem, OutsideCoverage, StationInSafetyZone
from app.resources import Resources
from core import Coverage, check_stop, points_outside


@dataclass(frozen=True)
class StationPoint:
    """A station to check: its position in the upload (None at plan time), id and lon/lat."""

    index: int | None
    id: str
    lon: float
    lat: float


def station_problems(
    model: CityModel,
    coverage: Coverage,
    stations: Sequence[StationPoint],
    safety_distance_m: float,
    max_radius_m: float,
) -> list[ErrorItem]:
    """One item per station the planner must not use, naming it, with the reason:
    `outside_city` (beyond PLANNER_MAX_CITY_RADIUS_M), `outside_coverage`, or
    `in_safety_zone` (closer to a building than `safety_distance_m`, the depot's test)."""
    if not stations:
        return []
    located = [
        (station, *model.projection.point_to_local(station.lon, station.lat))
        for station in stations
    ]
    outside = points_outside(
        coverage,
        np.array([x for _, x, _ in located], dtype=float),
        np.array([y for _, _, y in located], dtype=float),
    )
    problems = []
    for (station, x, y), uncovered in zip(located, outside.tolist(), strict=True):
        item = _problem(model, station, x, y, uncovered, safety_distance_m, max_radius_m)
        if item is not None:
            problems.append(item)
    return problems


def _problem(
    model: CityModel,
    station: StationPoint,
    x: float,
    y: float,
    uncovered: bool,
    safety_distance_m: float,
    max_radius_m: float,
) -> ErrorItem | None:
    def item(reason: str, message: str) -> ErrorItem:
        return ErrorItem(index=station.index, id=station.id, reason=reason, message=message)

    if math.hypot(x, y) > max_radius_m:
        return item("outside_city", f"more than {max_radius_m:g} m from the city centre")
    if uncovered:
        return item("outside_coverage", "outside the city's coverage")
    stop = check_stop(model.index, (x, y, 0.0), safety_distance_m)
    if not stop.usable:
        return item(
            "in_safety_zone",
            f"{stop.clearance_m:.2f} m from building {stop.building_id!r}, inside the safety "
            f"distance of {safety_distance_m:g} m",
        )
    return None


def check_station_upload(
    session: Session,
    resources: Resources,
    tenant_id: str,
    city_id: str,
    stations: list[StationPoint],
) -> None:
    """Refuse (422, nothing stored) stations the planner could not use: outside the city or its
    coverage (`outside_coverage`), or inside a building's safety zone at
    PLANNER_DEFAULT_SAFETY_DISTANCE_M (`station_in_safety_zone`). Every offender is listed.
    A city without buildings cannot check them: `no_buildings`."""
    if not stations:
        return
    settings = resources.settings
    city = CityService(session, resources, tenant_id).require(city_id)
    model = BuildingService(session, resources, tenant_id).city_model(city)
    coverage = planning_coverage(city, model)
    problems = station_problems(
        model, coverage, stations, settings.default_safety_distance_m, settings.max_city_radius_m
    )
    if not problems:
        return
    if any(p.reason != "in_safety_zone" for p in problems):
        raise OutsideCoverage(
            f"{len(problems)} station(s) the planner could not use; nothing was stored", problems
        )
    raise StationInSafetyZone(
        f"{len(problems)} station(s) inside a building's safety zone of "
        f"{settings.default_safety_distance_m:g} m; nothing was stored",
        problems,
    )
