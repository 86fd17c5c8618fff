"""A city's restriction airspace: the uploaded set (PUT replaces it, versioned, ETag/If-Match
as for buildings) and temporary volumes (POST, DELETE). Every feature is checked before
anything is stored (`features`), then placed in the city's local metres and held to its
coverage: a volume wholly outside it can never matter and is most likely a wrong
coordinate order (422 `outside_coverage`, with its index)."""

from __future__ import annotations

from collections.abc import Sequence
from datetime import datetime
from typing import Any

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry
from sqlalchemy.orm import Session

from app.cities.buildings import BuildingService, projection_of
from app.cities.coverage import planning_coverage
from app.cities.geojson_import import BadFeature, feature_list
from app.cities.models import City
from app.cities.projection import LocalProjection
from app.cities.repository import CityRepository
from app.cities.service import CityService
from app.common.etag import if_match_passes, version_etag
from app.common.geojson import Geometry, rfc7946_geometry
from app.db.base import new_id, utcnow
from app.errors import (
    CityNotFound,
    ErrorItem,
    InvalidFeatures,
    InvalidGeoJson,
    PreconditionFailed,
    RestrictionNotFound,
    TooManyRestrictions,
)
from app.resources import Resources
from app.restrictions.features import (
    ParsedRestriction,
    RestrictionKind,
    circle_polygon,
    parse_feature,
)
from app.restrictions.models import RestrictionRecord
from app.restrictions.repository import RestrictionRepository
from app.restrictions.schedule import city_plans, departure_of, legs_through
from app.restrictions.schemas import (
    AffectedLeg,
    AffectedPlan,
    AffectedPlans,
    RestrictionCollection,
    RestrictionOut,
    RestrictionProperties,
    RestrictionSource,
    RestrictionUploadResult,
    Volume4DOut,
)
from app.restrictions.volume4d import to_volume4d
from core import KeepOutVolume, Restriction

MAX_RESTRICTIONS_PER_CITY = 1_000
"""Uploaded and temporary volumes together: a city's NOTAMs and standing zones, with room."""


class RestrictionService:
    def __init__(self, session: Session, resources: Resources, tenant_id: str) -> None:
        self.session = session
        self.resources = resources
        self.tenant_id = tenant_id
        self.restrictions = RestrictionRepository(session)
        self.cities = CityRepository(session)

    # -- writing ------------------------------------------------------------------------------
    def put(
        self, city_id: str, document: Any, if_match: frozenset[str] | None
    ) -> RestrictionUploadResult:
        """Replace the uploaded set, atomically: every feature valid and in the coverage, or
        422 listing each bad one by index and nothing stored."""
        city = self._city(city_id)
        features = feature_list(document)
        temporary = self.restrictions.temporary_ids(city_id)
        if len(features) + len(temporary) > MAX_RESTRICTIONS_PER_CITY:
            raise TooManyRestrictions(
                f"{len(features)} uploaded and {len(temporary)} temporary volumes; at most "
                f"{MAX_RESTRICTIONS_PER_CITY} per city"
            )
        placed = self._checked(city, features, taken=temporary)
        self.session.rollback()  # end the reads: the lock must be the first statement
        locked = self._locked(city_id)
        current = self.restrictions.version(city_id)
        if not if_match_passes(if_match, current):
            raise PreconditionFailed(
                f"the current restriction version is {current}",
                headers={"ETag": version_etag(current)},
            )
        version = current + 1
        rows = [
            _row(locked.id, parsed, footprint, parsed.restriction_id or new_id(), version, index)
            for index, (parsed, footprint) in enumerate(placed)
        ]
        self.restrictions.replace_set(city_id, version, rows)
        self.session.commit()
        return RestrictionUploadResult(
            city_id=city_id, version=version, restriction_count=len(rows)
        )

    def create(self, city_id: str, document: Any) -> RestrictionOut:
        """Add one temporary volume (its id is made here)."""
        city = self._city(city_id)
        if isinstance(document, dict) and ("id" in document):
            raise InvalidGeoJson("a temporary restriction gets its id from the service: omit `id`")
        if len(self.restrictions.all(city_id)) >= MAX_RESTRICTIONS_PER_CITY:
            raise TooManyRestrictions(f"the city holds {MAX_RESTRICTIONS_PER_CITY} volumes already")
        [(parsed, footprint)] = self._checked(city, [document], taken=set())
        self.session.rollback()
        locked = self._locked(city_id)
        record = RestrictionRecord(**_row(locked.id, parsed, footprint, new_id(), None, 0))
        self.restrictions.add(record)
        self.session.commit()
        return restriction_out(record, utcnow())

    def delete(self, city_id: str, restriction_id: str) -> None:
        """Remove one restriction, temporary or uploaded (the set's version stays)."""
        self._city(city_id)
        self.restrictions.delete(self._record(city_id, restriction_id))
        self.session.commit()

    # -- reading ------------------------------------------------------------------------------
    def collection(self, city_id: str) -> RestrictionCollection:
        self._city(city_id)
        now = utcnow()
        return RestrictionCollection(
            city_id=city_id,
            version=self.restrictions.version(city_id),
            features=[restriction_out(r, now) for r in self.restrictions.all(city_id)],
        )

    def get(self, city_id: str, restriction_id: str) -> RestrictionOut:
        self._city(city_id)
        return restriction_out(self._record(city_id, restriction_id), utcnow())

    def volume4d(self, city_id: str, restriction_id: str, ground_w84_m: float) -> Volume4DOut:
        self._city(city_id)
        record = self._record(city_id, restriction_id)
        return Volume4DOut(id=record.restriction_id, volumes=to_volume4d(record, ground_w84_m))

    def affected_plans(self, city_id: str, restriction_id: str) -> AffectedPlans:
        """The city's stored plans (the latest MAX_PLANS_SCANNED) with legs not yet flown
        that cross the restriction while it is active: what a dispatcher re-plans."""
        city = self._city(city_id)
        restriction = core_restriction(self._record(city_id, restriction_id))
        projection = projection_of(city)
        now = utcnow()
        items = []
        for record in city_plans(self.session, city_id, self.tenant_id):
            legs = legs_through(record, restriction, projection, now)
            if legs:
                items.append(
                    AffectedPlan(
                        plan_id=record.id,
                        departure_time=departure_of(record),
                        legs=[
                            AffectedLeg(
                                trip=leg.trip,
                                leg=leg.leg,
                                from_id=leg.from_id,
                                to_id=leg.to_id,
                                departs_at=leg.departs_at,
                                arrives_at=leg.arrives_at,
                            )
                            for leg in legs
                        ],
                    )
                )
        return AffectedPlans(city_id=city_id, restriction_id=restriction_id, plans=items)

    # -- helpers ------------------------------------------------------------------------------
    def _city(self, city_id: str) -> City:
        return CityService(self.session, self.resources, self.tenant_id).require(city_id)

    def _locked(self, city_id: str) -> City:
        city = self.cities.lock(city_id, self.tenant_id)
        if city is None:
            raise CityNotFound(f"no city with id {city_id!r}")
        return city

    def _record(self, city_id: str, restriction_id: str) -> RestrictionRecord:
        record = self.restrictions.get(city_id, restriction_id)
        if record is None:
            raise RestrictionNotFound(f"city {city_id!r} has no restriction {restriction_id!r}")
        return record

    def _checked(
        self, city: City, features: Sequence[Any], taken: set[str]
    ) -> list[tuple[ParsedRestriction, BaseGeometry]]:
        """Each feature parsed and placed in local metres, or 422 listing every bad one."""
        parsed: list[tuple[int, ParsedRestriction]] = []
        errors: list[ErrorItem] = []
        seen = set(taken)
        for index, feature in enumerate(features):
            try:
                restriction = parse_feature(feature)
                if restriction.restriction_id in seen:
                    raise BadFeature(
                        "duplicate_id", f"id {restriction.restriction_id!r} is already used"
                    )
            except BadFeature as bad:
                errors.append(ErrorItem(index=index, reason=bad.reason, message=str(bad)))
                continue
            if restriction.restriction_id is not None:
                seen.add(restriction.restriction_id)
            parsed.append((index, restriction))
        placed: list[tuple[ParsedRestriction, BaseGeometry]] = []
        if parsed:
            model = BuildingService(self.session, self.resources, self.tenant_id).city_model(city)
            coverage = planning_coverage(city, model)
            for index, restriction in parsed:
                footprint = local_footprint(restriction, model.projection)
                problem = _placement_problem(footprint, coverage)
                if problem is not None:
                    errors.append(ErrorItem(index=index, id=restriction.restriction_id, **problem))
                placed.append((restriction, footprint))
        if errors:
            errors.sort(key=lambda e: e.index or 0)
            raise InvalidFeatures(f"{len(errors)} invalid feature(s); nothing was stored", errors)
        return placed


def local_footprint(restriction: ParsedRestriction, projection: LocalProjection) -> BaseGeometry:
    """The outline in the city's local metres (a circle as its circumscribing polygon)."""
    if restriction.radius_m is not None:
        x, y = projection.point_to_local(restriction.shape.x, restriction.shape.y)
        return circle_polygon(x, y, restriction.radius_m)
    local: BaseGeometry = projection.geometries_to_local(
        np.array([restriction.shape], dtype=object)
    )[0]
    return local


def _placement_problem(footprint: BaseGeometry, coverage: BaseGeometry) -> dict[str, str] | None:
    if not footprint.is_valid:
        why = shapely.is_valid_reason(footprint)
        return {"reason": "self_intersection", "message": f"invalid in local metres: {why}"}
    if not coverage.intersects(footprint):
        return {
            "reason": "outside_coverage",
            "message": "the volume lies wholly outside the city's coverage",
        }
    return None


def _row(
    city_id: str,
    parsed: ParsedRestriction,
    footprint: BaseGeometry,
    restriction_id: str,
    set_version: int | None,
    index: int,
) -> dict[str, Any]:
    return {
        "city_id": city_id,
        "restriction_id": restriction_id,
        "set_version": set_version,
        "feature_index": index,
        "kind": parsed.kind.value,
        "name": parsed.name,
        "reason": parsed.reason,
        "floor_m": parsed.floor_m,
        "ceiling_m": parsed.ceiling_m,
        "max_altitude_m": parsed.max_altitude_m,
        "radius_m": parsed.radius_m,
        "valid_from": parsed.valid_from,
        "valid_until": parsed.valid_until,
        "geometry_json": shapely.to_geojson(parsed.shape),
        "footprint_wkb": shapely.to_wkb(footprint),
        "created_at": utcnow(),
    }


def is_active(record: RestrictionRecord, at: datetime) -> bool:
    return (record.valid_from is None or record.valid_from <= at) and (
        record.valid_until is None or at <= record.valid_until
    )


def restriction_out(record: RestrictionRecord, now: datetime) -> RestrictionOut:
    geometry = rfc7946_geometry(shapely.from_geojson(record.geometry_json))
    return RestrictionOut(
        id=record.restriction_id,
        geometry=Geometry(type=geometry["type"], coordinates=geometry["coordinates"]),
        properties=RestrictionProperties(
            id=record.restriction_id,
            kind=RestrictionKind(record.kind),
            source=RestrictionSource.TEMPORARY
            if record.set_version is None
            else RestrictionSource.UPLOADED,
            name=record.name,
            reason=record.reason,
            floor_m=record.floor_m,
            ceiling_m=record.ceiling_m,
            max_altitude_m=record.max_altitude_m,
            radius_m=record.radius_m,
            valid_from=record.valid_from,
            valid_until=record.valid_until,
            active_now=is_active(record, now),
        ),
    )


def keep_out_volume(record: RestrictionRecord) -> KeepOutVolume:
    """The planner's form: the footprint between where the kept-out airspace starts (the
    floor, or an altitude limit's maximum) and the ceiling (unlimited: infinity)."""
    lower = record.max_altitude_m if record.kind == RestrictionKind.ALTITUDE_LIMIT else None
    return KeepOutVolume(
        footprint=shapely.from_wkb(record.footprint_wkb),
        floor_m=record.floor_m if lower is None else lower,
        ceiling_m=float("inf") if record.ceiling_m is None else record.ceiling_m,
        id=record.restriction_id,
    )


def core_restriction(record: RestrictionRecord) -> Restriction:
    """The restriction as the planner takes it (times in Unix seconds)."""
    return Restriction(
        keep_out_volume(record),
        active_from_s=record.valid_from.timestamp() if record.valid_from else float("-inf"),
        active_until_s=record.valid_until.timestamp() if record.valid_until else float("inf"),
    )
