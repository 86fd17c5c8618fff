"""A restriction Feature, parsed and checked: what PUT (each feature of a collection) and POST
(one feature) accept, field by field after ASTM F3548 Volume4D.

- geometry: a Polygon or MultiPolygon (Volume3D `outline_polygon`), or a Point with
  `radius_m` (`outline_circle`);
- `floor_m` / `ceiling_m`: metres above the ground (`altitude_lower` / `altitude_upper`);
  omitted, the ground and unlimited;
- `kind`: `no_fly` (nothing flies between floor and ceiling) or `altitude_limit` with
  `max_altitude_m` (nothing flies above it, up to the ceiling: fly under it or around);
- `valid_from` / `valid_until`: RFC 3339 with a time zone (`time_start` / `time_end`);
  omitted, always;
- `name` and `reason`: shown in answers.

Every problem is a `BadFeature` with a stable reason, reported with the feature's index.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Any

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon
from shapely.geometry.base import BaseGeometry

from app.cities.geojson_import import MAX_ID_LENGTH, BadFeature, polygon_rings
from app.common.geojson import MAX_POSITION_HEIGHT_M
from app.common.text import INVALID_CHARACTERS_REASON, has_unsafe_characters

MAX_RADIUS_M = 50_000.0
"""The widest circle accepted: a NOTAM's largest temporary flight restrictions are some 30 NM."""
MAX_VERTICES = 5_000
"""Positions per restriction outline."""
CIRCLE_SIDES = 32
"""A circle reaches the planner as the regular polygon circumscribing it (sides tangent to
the circle, so it holds all of it; 0.5 % wider at the vertices)."""
MAX_TEXT = {"name": 200, "reason": 500}


class RestrictionKind(enum.StrEnum):
    NO_FLY = "no_fly"
    """No flight between `floor_m` and `ceiling_m`."""
    ALTITUDE_LIMIT = "altitude_limit"
    """No flight above `max_altitude_m` (up to `ceiling_m`): fly under it or around it."""


@dataclass(frozen=True)
class ParsedRestriction:
    """One checked restriction, geometry in WGS84 (a circle's centre and radius)."""

    restriction_id: str | None
    kind: RestrictionKind
    name: str | None
    reason: str | None
    floor_m: float
    ceiling_m: float | None
    max_altitude_m: float | None
    radius_m: float | None
    valid_from: datetime | None
    valid_until: datetime | None
    geometry: dict[str, Any]
    shape: BaseGeometry
    """The outline (Polygon, MultiPolygon) or the circle's centre (Point), WGS84."""

    @property
    def lower_m(self) -> float:
        """Where the kept-out airspace starts: the floor, or an altitude limit's maximum."""
        if self.kind is RestrictionKind.ALTITUDE_LIMIT:
            assert self.max_altitude_m is not None
            return self.max_altitude_m
        return self.floor_m


def parse_feature(feature: Any) -> ParsedRestriction:
    """The restriction of one Feature, or `BadFeature` saying what is wrong."""
    if not isinstance(feature, dict) or feature.get("type") != "Feature":
        raise BadFeature("not_a_feature", "each element of `features` must be a Feature")
    properties = feature.get("properties") or {}
    if not isinstance(properties, dict):
        raise BadFeature("invalid_properties", "`properties` must be an object or null")
    kind = _kind(properties.get("kind"))
    floor_m = _height(properties, "floor_m", 0.0)
    ceiling = properties.get("ceiling_m")
    ceiling_m = None if ceiling is None else _height(properties, "ceiling_m", 0.0)
    max_altitude_m = _max_altitude(kind, properties)
    lower = max_altitude_m if max_altitude_m is not None else floor_m
    if ceiling_m is not None and ceiling_m <= lower:
        raise BadFeature(
            "floor_above_ceiling",
            f"the restricted airspace starts at {lower:g} m, not below its ceiling_m {ceiling_m:g}",
        )
    valid_from = _time(properties, "valid_from")
    valid_until = _time(properties, "valid_until")
    if valid_from is not None and valid_until is not None and valid_until <= valid_from:
        raise BadFeature("valid_until_before_valid_from", "valid_until must be after valid_from")
    geometry = feature.get("geometry")
    radius_m = properties.get("radius_m")
    shape, radius = _shape(geometry, radius_m)
    return ParsedRestriction(
        restriction_id=_id(feature, properties),
        kind=kind,
        name=_text(properties, "name"),
        reason=_text(properties, "reason"),
        floor_m=floor_m,
        ceiling_m=ceiling_m,
        max_altitude_m=max_altitude_m,
        radius_m=radius,
        valid_from=valid_from,
        valid_until=valid_until,
        geometry=geometry if isinstance(geometry, dict) else {},
        shape=shape,
    )


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _kind(value: Any) -> RestrictionKind:
    if value is None:
        return RestrictionKind.NO_FLY
    try:
        return RestrictionKind(value)
    except ValueError:
        raise BadFeature(
            "invalid_kind", f"kind must be one of {[k.value for k in RestrictionKind]}"
        ) from None


def _height(properties: dict[str, Any], name: str, default: float) -> float:
    value = properties.get(name, default)
    if value is None:
        return default
    if not _number(value) or not 0.0 <= value <= MAX_POSITION_HEIGHT_M:
        raise BadFeature(
            f"invalid_{name}",
            f"{name} must be a number of metres in [0, {MAX_POSITION_HEIGHT_M:g}]",
        )
    return float(value)


def _max_altitude(kind: RestrictionKind, properties: dict[str, Any]) -> float | None:
    value = properties.get("max_altitude_m")
    if kind is RestrictionKind.NO_FLY:
        if value is not None:
            raise BadFeature("unexpected_max_altitude_m", "max_altitude_m is for altitude_limit")
        return None
    if value is None:
        raise BadFeature("missing_max_altitude_m", "an altitude_limit needs max_altitude_m")
    if properties.get("floor_m") is not None:
        raise BadFeature(
            "unexpected_floor_m", "an altitude_limit starts at its max_altitude_m: omit floor_m"
        )
    return _height(properties, "max_altitude_m", 0.0)


def _time(properties: dict[str, Any], name: str) -> datetime | None:
    value = properties.get(name)
    if value is None:
        return None
    if not isinstance(value, str) or len(value) > 64:
        raise BadFeature(f"invalid_{name}", f"{name} must be an RFC 3339 date-time string")
    try:
        parsed = datetime.fromisoformat(value)
    except ValueError:
        raise BadFeature(f"invalid_{name}", f"{name} is not an RFC 3339 date-time") from None
    if parsed.tzinfo is None:
        raise BadFeature(f"invalid_{name}", f"{name} needs a time zone (Z or +hh:mm)")
    return parsed.astimezone(UTC)


def _text(properties: dict[str, Any], name: str) -> str | None:
    value = properties.get(name)
    if value is None:
        return None
    if not isinstance(value, str) or len(value) > MAX_TEXT[name]:
        raise BadFeature(
            f"invalid_{name}", f"{name} must be a string of at most {MAX_TEXT[name]} characters"
        )
    if has_unsafe_characters(value):
        raise BadFeature(INVALID_CHARACTERS_REASON, f"control or bidi characters in {name}")
    return value


def _id(feature: dict[str, Any], properties: dict[str, Any]) -> str | None:
    raw = feature.get("id", properties.get("id"))
    if raw is None:
        return None
    if (
        isinstance(raw, bool)
        or not isinstance(raw, (str, int))
        or not 0 < len(str(raw)) <= MAX_ID_LENGTH
    ):
        raise BadFeature("invalid_id", f"id must be a string or integer of 1 to {MAX_ID_LENGTH}")
    if has_unsafe_characters(str(raw)):
        raise BadFeature(INVALID_CHARACTERS_REASON, "control or bidi characters in id")
    return str(raw)


def _shape(geometry: Any, radius_m: Any) -> tuple[BaseGeometry, float | None]:
    """The outline, or a circle's centre and radius; `self_intersection` for an outline that
    crosses itself (rings are never repaired here: a restriction's edge is the operator's)."""
    if isinstance(geometry, dict) and geometry.get("type") == "Point":
        return _circle_centre(geometry, radius_m)
    if radius_m is not None:
        raise BadFeature("unexpected_radius_m", "radius_m is for a Point (a circle)")
    is_multi, parts = polygon_rings(geometry)
    if sum(len(ring) for rings in parts for ring in rings) > MAX_VERTICES:
        raise BadFeature("too_many_vertices", f"at most {MAX_VERTICES} positions per outline")
    polygons = [Polygon(rings[0][:, :2], [r[:, :2] for r in rings[1:]]) for rings in parts]
    shape: BaseGeometry = MultiPolygon(polygons) if is_multi else polygons[0]
    if shape.is_empty or shape.area <= 0:
        raise BadFeature("empty_geometry", "the outline has no area")
    if not shape.is_valid:
        raise BadFeature(
            "self_intersection", f"the outline is invalid: {shapely.is_valid_reason(shape)}"
        )
    return shape, None


def _circle_centre(geometry: dict[str, Any], radius_m: Any) -> tuple[BaseGeometry, float]:
    coordinates = geometry.get("coordinates")
    if (
        not isinstance(coordinates, list)
        or len(coordinates) not in (2, 3)
        or not all(_number(v) for v in coordinates)
    ):
        raise BadFeature("invalid_coordinates", "a Point's coordinates are 2 or 3 finite numbers")
    lon, lat = float(coordinates[0]), float(coordinates[1])
    if not (-180 <= lon <= 180 and -90 <= lat <= 90):
        raise BadFeature(
            "coordinates_out_of_range", "longitude in [-180, 180], latitude in [-90, 90]"
        )
    if radius_m is None:
        raise BadFeature("missing_radius_m", "a Point restriction is a circle: give radius_m")
    if not _number(radius_m) or not 0 < radius_m <= MAX_RADIUS_M:
        raise BadFeature("invalid_radius_m", f"radius_m must be in (0, {MAX_RADIUS_M:g}] m")
    return shapely.Point(lon, lat), float(radius_m)


def circle_polygon(x_m: float, y_m: float, radius_m: float) -> Polygon:
    """The regular polygon circumscribing the circle (local metres): it holds every point of
    the circle, so keeping out of it keeps out of the circle."""
    angles = (np.arange(CIRCLE_SIDES) + 0.5) * (2.0 * math.pi / CIRCLE_SIDES)
    reach = radius_m / math.cos(math.pi / CIRCLE_SIDES)
    return Polygon(np.column_stack((x_m + reach * np.cos(angles), y_m + reach * np.sin(angles))))
