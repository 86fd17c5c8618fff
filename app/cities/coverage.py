"""A city's coverage: the area its data describes, outside which nothing is planned.

By default it is the area the current building version covers (`core.airspace.coverage.
building_coverage`: the buildings' convex hull grown by PLANNER_COVERAGE_MARGIN_M, clipped to
PLANNER_MAX_CITY_RADIUS_M); an operator can replace it with a polygon of their own (PUT), and
go back to the default (DELETE). A city without buildings has no default coverage: paths and
plans there are refused (`no_buildings`) unless an operator stored an empty building version
on purpose (allow_empty) and uploaded a coverage, declaring that area free of buildings. A
city never uploaded is refused whatever its coverage.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon
from sqlalchemy.orm import Session

from app.cities.buildings import BuildingService, projection_of
from app.cities.cache import CityModel
from app.cities.geojson_import import BadFeature, polygon_rings
from app.cities.models import City
from app.cities.projection import LocalProjection
from app.cities.repository import CityRepository
from app.cities.schemas import CoverageOut, CoverageProperties, CoverageSource
from app.cities.service import CityService
from app.common.geojson import Geometry, rfc7946_geometry
from app.errors import (
    CityNotFound,
    ErrorItem,
    InvalidCoverage,
    InvalidGeoJson,
    NoBuildings,
    OutsideCity,
)
from app.resources import Resources
from core import Coverage, points_outside


def planning_coverage(city: City, model: CityModel) -> Coverage:
    """The coverage paths and plans in `model` (the city's current version) are held to."""
    require_buildings(city)
    if city.coverage_wkb is not None:
        uploaded: Coverage = shapely.from_wkb(city.coverage_wkb)
        return uploaded
    if model.building_coverage is None:
        raise NoBuildings(
            f"building version {model.version} of city {city.id!r} has no buildings, so no "
            "coverage: upload buildings, or a coverage declaring the area free of them"
        )
    return model.building_coverage


def require_buildings(city: City) -> None:
    """Refuse planning in a city never uploaded, before its (absent) model is loaded."""
    if city.building_version == 0:
        raise NoBuildings(f"city {city.id!r} has never had buildings uploaded")


def outside_items(
    coverage: Coverage, points: Sequence[tuple[ErrorItem, float, float]]
) -> list[ErrorItem]:
    """The items (naming each point) whose point (local metres) lies outside `coverage`."""
    if not points:
        return []
    x = np.array([p[1] for p in points], dtype=float)
    y = np.array([p[2] for p in points], dtype=float)
    outside = points_outside(coverage, x, y)
    return [points[i][0] for i in np.flatnonzero(outside).tolist()]


def geometry_out(area: Coverage, projection: LocalProjection) -> Geometry:
    wgs84 = projection.geometries_to_wgs84(np.array([area], dtype=object))[0]
    mapping = rfc7946_geometry(wgs84)
    return Geometry(type=mapping["type"], coordinates=mapping["coordinates"])


class CoverageService:
    def __init__(self, session: Session, resources: Resources, tenant_id: str) -> None:
        self.session = session
        self.resources = resources
        self.tenant_id = tenant_id
        self.cities = CityRepository(session)

    def get(self, city_id: str) -> CoverageOut:
        city = CityService(self.session, self.resources, self.tenant_id).require(city_id)
        if city.coverage_wkb is not None:
            return self._out(city, shapely.from_wkb(city.coverage_wkb), CoverageSource.UPLOADED)
        if city.building_version == 0:
            return self._out(city, None, CoverageSource.NONE)
        model = BuildingService(self.session, self.resources, self.tenant_id).city_model(city)
        source = CoverageSource.BUILDINGS if model.building_coverage else CoverageSource.NONE
        return self._out(city, model.building_coverage, source)

    def put(self, city_id: str, document: Any) -> CoverageOut:
        """Store the operator's coverage; 422 and nothing stored unless it is a valid polygon
        within PLANNER_MAX_CITY_RADIUS_M of the centre."""
        geometry = _geometry_of(document)
        city = self._locked(city_id)
        local = projection_of(city).geometries_to_local(np.array([geometry], dtype=object))[0]
        if not local.is_valid:
            raise InvalidCoverage(
                f"the coverage is invalid in local metres: {shapely.is_valid_reason(local)}"
            )
        radius_m = self.resources.settings.max_city_radius_m
        reach_m = float(np.max(np.hypot(*shapely.get_coordinates(local).T)))
        if reach_m > radius_m:
            raise OutsideCity(
                f"the coverage reaches {reach_m:.0f} m from the city centre; at most "
                f"{radius_m:g} m (PLANNER_MAX_CITY_RADIUS_M)",
                [ErrorItem(field="coverage", reason="outside_city", message="too far")],
            )
        city.coverage_wkb = shapely.to_wkb(local)
        self.session.commit()
        return self._out(city, local, CoverageSource.UPLOADED)

    def delete(self, city_id: str) -> None:
        """Go back to the default coverage (the buildings')."""
        city = self._locked(city_id)
        city.coverage_wkb = None
        self.session.commit()

    def _locked(self, city_id: str) -> City:
        city = self.cities.lock(city_id, self.tenant_id)
        if city is None:
            raise CityNotFound(f"no city with id {city_id!r}")
        return city

    def _out(self, city: City, area: Any, source: CoverageSource) -> CoverageOut:
        margin = (
            self.resources.settings.coverage_margin_m
            if source is CoverageSource.BUILDINGS
            else None
        )
        return CoverageOut(
            id=f"coverage-{city.id}",
            geometry=geometry_out(area, projection_of(city)) if area is not None else None,
            properties=CoverageProperties(
                city_id=city.id,
                source=source,
                building_version=city.building_version,
                margin_m=margin,
                area_m2=float(area.area) if area is not None else None,
            ),
        )


def _geometry_of(document: Any) -> Polygon | MultiPolygon:
    """The WGS84 polygon of a PUT body (a Polygon or MultiPolygon, bare or in a Feature)."""
    if not isinstance(document, dict):
        raise InvalidGeoJson("body must be a GeoJSON Polygon, MultiPolygon or Feature")
    geometry = document.get("geometry") if document.get("type") == "Feature" else document
    try:
        is_multi, parts = polygon_rings(geometry)
    except BadFeature as bad:
        raise InvalidCoverage(
            bad.message, [ErrorItem(field="coverage", reason=bad.reason, message=bad.message)]
        ) from bad
    polygons = [Polygon(rings[0], rings[1:]) for rings in parts]
    area = MultiPolygon(polygons) if is_multi else polygons[0]
    if not area.is_valid:
        reason = str(shapely.is_valid_reason(area))
        raise InvalidCoverage(
            f"the coverage is not a valid polygon: {reason}",
            [ErrorItem(field="coverage", reason="invalid_geometry", message=reason)],
        )
    if area.is_empty or area.area <= 0:
        raise InvalidCoverage("the coverage has no area")
    return area
