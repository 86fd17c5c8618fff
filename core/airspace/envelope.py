"""Elliptic envelopes around buildings (seed paper, Section 3.2, corrected).

The paper takes a footprint's half-length and half-width as semi-axes and adds the safety
distance `r` to both. That ellipse does not even contain a 100 m x 10 m block (its corners stick
out), and adding `r` to semi-axes is not growing the ellipse by `r` (see ../shared/NOTES.md).
Here the ellipse encloses the footprint grown by `r` (its Minkowski sum with a disc of radius
`r`), so any point outside the ellipse is horizontally more than `r` from the building:

1. Take the footprint's convex hull (holes and separate parts cannot matter to a convex
   envelope).
2. Choose the ellipse's centre and axes: the centroid and principal axes of inertia of the
   hull grown by `r` (approximated by the hull with each corner arc replaced by two chords).
   Inertia is what a minimum-area ellipse follows: for a triangle the minimum ellipse is its
   inertia ellipse scaled; for shapes symmetric about two axes it is centred and aligned with
   them. Growing first matters for small buildings, which `r` makes rounder.
3. Choose the semi-axes: an ellipse centred at c with squared semi-axes A, B along the frame's
   axes contains a convex set iff, in every direction theta, its support
   sqrt(A cos^2 + B sin^2) is at least the set's (the grown hull's support is the hull's plus
   `r`). Squared, these constraints are linear in (A, B); in a few sampled directions the
   minimum of A B lies at the intersection of two of them, so every pair is tried, scaled up
   to satisfy all, and the smallest kept. No iteration: a city's buildings are fitted at once
   with numpy over ragged arrays (all hull vertices concatenated, reduced per building).
4. Rescale the ellipse about its centre, in its final parameterisation (the stored angle and
   semi-axes, in coordinates relative to the footprint's own centre), so that every vertex of
   regular polygons CIRCUMSCRIBING the discs of radius `r` around the hull's vertices lies
   inside (vertices at `r / cos(pi / n)`, the polygons aligned with the ellipse's axes;
   shapely's `buffer` would not do: its arcs are chords whose vertices lie on the circle, so
   its polygon lies slightly inside the true grown set).
   The ellipse is convex and contains the vertices, so it contains the polygons' convex hull,
   which contains the grown hull. Steps 2 and 3 only shape the ellipse; this step makes it safe.

Compared with the minimum-area ellipse (Khachiyan's algorithm, which this module used before:
1-5 ms per building, 20-100 s for a city) the area is a median 0.3-0.6 % and at the 95th
percentile 6-7 % larger on Tokyo's buildings (within 2 % of the optimum on rectangles), and the
fit is about 200 times faster: some 55,000 buildings per second on one core (`python -m
bench.envelopes`). A batched Khachiyan was measured too: 40 ms per iteration for 23,375
buildings, and it needs hundreds.

The envelope is the planner's approximation only; safety is judged against the real prisms by
`core.verify`, which shares no code with this module.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple, Protocol

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon

from core.airspace.ellipse import unit_frame
from core.model import Building, FloatArray

_SUPPORT_DIRECTIONS = 9
"""Directions, evenly spread over a quarter turn of the ellipse's frame, in which the ellipse's
support must cover the grown hull's (by symmetry a quarter turn stands for all four). They only
shape the fit, the rescale makes it safe; on Tokyo's buildings 9 (every 11.25 degrees) gives
areas 0.2 % larger on average than 17, 5 gives 0.9 % larger, and pairs of them cost
quadratically."""

_CHECK_DISC_SIDES = 64
"""Sides of the circumscribing polygons the ellipse is rescaled to contain (safety): a side
64-gon exceeds the disc by at most r * (1 / cos(pi / 64) - 1), about 0.12 % of r."""

_ROUNDOFF = 1e-9
"""Relative growth after the exact rescale, so rounding cannot put a checked point outside."""

_CHUNK = 2048
"""Buildings fitted per numpy pass: bounds the memory of the check points (64 per hull vertex)
and keeps the arrays in cache; the result does not depend on it."""

_ANGLES = np.linspace(0.0, math.pi / 2.0, _SUPPORT_DIRECTIONS)
_COS, _SIN = np.cos(_ANGLES), np.sin(_ANGLES)
_FIRST, _SECOND = np.triu_indices(_SUPPORT_DIRECTIONS, 1)
_PAIR_DET = _COS[_FIRST] ** 2 * _SIN[_SECOND] ** 2 - _COS[_SECOND] ** 2 * _SIN[_FIRST] ** 2
_RING_ANGLES = (np.arange(_CHECK_DISC_SIDES) + 0.5) * (2.0 * math.pi / _CHECK_DISC_SIDES)
_QUARTER_RING = np.column_stack((np.cos(_RING_ANGLES), np.sin(_RING_ANGLES)))[
    : _CHECK_DISC_SIDES // 4
] / math.cos(math.pi / _CHECK_DISC_SIDES)
"""The first quadrant's vertices of the regular polygon circumscribing the unit disc, which has
no vertex on an axis."""


@dataclass(frozen=True)
class Envelope:
    """An elliptic cylinder around one building, from the ground to `top_m`.

    The ellipse (centre, semi-axes `semi_major_m` >= `semi_minor_m`, major axis at `angle_rad`
    from +x) encloses the footprint grown by `safety_distance_m`. Outside the ellipse, or above
    `top_m`, a point is at least `safety_distance_m` from the building.
    """

    building_id: str
    center_x_m: float
    center_y_m: float
    semi_major_m: float
    semi_minor_m: float
    angle_rad: float
    roof_m: float
    safety_distance_m: float

    @property
    def top_m(self) -> float:
        """Roof plus safety distance: above it the building is more than `r` away vertically."""
        return self.roof_m + self.safety_distance_m

    def quadratic_form(self, x: FloatArray, y: FloatArray) -> FloatArray:
        """The ellipse's quadratic form at (x, y): < 1 inside, 1 on the boundary, > 1 outside."""
        dx = np.asarray(x, dtype=float) - self.center_x_m
        dy = np.asarray(y, dtype=float) - self.center_y_m
        cos_a, sin_a = math.cos(self.angle_rad), math.sin(self.angle_rad)
        u, v = unit_frame(dx, dy, cos_a, sin_a, self.semi_major_m, self.semi_minor_m)
        result: FloatArray = u * u + v * v
        return result

    def contains_xy(self, x: FloatArray, y: FloatArray) -> np.ndarray:
        """Whether each (x, y) is inside or on the ellipse (vectorised)."""
        return np.asarray(self.quadratic_form(x, y) <= 1.0)

    def contains(self, x: FloatArray, y: FloatArray, z: FloatArray) -> np.ndarray:
        """Whether each (x, y, z) is inside the elliptic cylinder below `top_m`: the region the
        planner must keep out of. Every point within `r` of the building is inside it."""
        return np.asarray(self.contains_xy(x, y) & (np.asarray(z, dtype=float) < self.top_m))

    def cap_contains(self, x: FloatArray, y: FloatArray, z: FloatArray) -> np.ndarray:
        """Whether each point is inside the paper's envelope (eqs. 5-6): the elliptic cylinder
        up to the roof topped by a half-ellipsoid of vertical semi-axis `r`.

        A shaping helper only, NOT a safety boundary: near its rim the cap is far thinner than
        `r` over the roof (see ../shared/NOTES.md). Use `contains` for clearance.
        """
        z_arr = np.asarray(z, dtype=float)
        rise = np.maximum(z_arr - self.roof_m, 0.0) / self.safety_distance_m
        return np.asarray(self.quadratic_form(x, y) + rise * rise <= 1.0)


class Footprinted(Protocol):
    """What a fit reads of a building: a `Building`, or a part of one the caller has already
    checked (re-validating the parts of a city's 100,000 footprints costs seconds)."""

    @property
    def footprint(self) -> Polygon | MultiPolygon: ...
    @property
    def height_m(self) -> float: ...
    @property
    def id(self) -> str: ...


def fit_envelope(building: Building, safety_distance_m: float) -> Envelope:
    """The envelope of one building: `fit_envelopes` on a batch of one, so a building gets the
    same envelope whether it is fitted alone or with its city."""
    return fit_envelopes([building], safety_distance_m)[0]


def fit_envelopes(buildings: Sequence[Footprinted], safety_distance_m: float) -> list[Envelope]:
    """For each building, in order, a small ellipse enclosing its footprint grown by the safety
    distance (see the module docstring for the construction and why). Each building's envelope
    depends on that building alone, not on the others in the batch."""
    r = float(safety_distance_m)
    if not (math.isfinite(r) and r > 0):
        raise ValueError(f"safety_distance_m must be finite and > 0, got {safety_distance_m!r}")
    envelopes: list[Envelope] = []
    for start in range(0, len(buildings), _CHUNK):
        envelopes.extend(_fit_chunk(buildings[start : start + _CHUNK], r))
    return envelopes


class _Hulls(NamedTuple):
    """Convex hulls of a batch as ragged arrays: every hull's vertices (without the closing
    repeat), concatenated, relative to their own hull's vertex mean `origin`."""

    points: FloatArray  # V x 2
    owner: np.ndarray  # V: index of the building each vertex belongs to
    starts: np.ndarray  # N: index of each building's first vertex
    origin: FloatArray  # N x 2


def _fit_chunk(buildings: Sequence[Footprinted], r: float) -> list[Envelope]:
    hulls = _hulls(buildings)
    center, axis, aspect = _inertia_frame(hulls, r)
    along, across = _semi_axes(hulls, center, axis, aspect, r)
    # The major axis is the frame's first axis or its second; its angle in (-pi/2, pi/2].
    swap = across > along
    major_x = np.where(swap, -axis[:, 1], axis[:, 0])
    major_y = np.where(swap, axis[:, 0], axis[:, 1])
    angles = [
        _half_turn(math.atan2(y, x))
        for x, y in zip(major_x.tolist(), major_y.tolist(), strict=True)
    ]
    # The rescale uses the cosines callers will compute (Envelope.quadratic_form), from the
    # angle as stored.
    cos_a = np.array([math.cos(a) for a in angles])
    sin_a = np.array([math.sin(a) for a in angles])
    semi_major = np.maximum(along, across)
    semi_minor = np.minimum(along, across)
    scale = _rescale(hulls, center, semi_major, semi_minor, cos_a, sin_a, r)
    center_world = center + hulls.origin
    return [
        Envelope(
            building_id=building.id,
            center_x_m=cx,
            center_y_m=cy,
            semi_major_m=a,
            semi_minor_m=b,
            angle_rad=angle,
            roof_m=float(building.height_m),
            safety_distance_m=r,
        )
        for building, cx, cy, a, b, angle in zip(
            buildings,
            center_world[:, 0].tolist(),
            center_world[:, 1].tolist(),
            (semi_major * scale).tolist(),
            (semi_minor * scale).tolist(),
            angles,
            strict=True,
        )
    ]


def _hulls(buildings: Sequence[Footprinted]) -> _Hulls:
    """The batch's convex hulls as ragged arrays. Coordinates are taken relative to each hull's
    vertex mean: real cities have coordinates of 1e5 m, which would cost the fit most of its
    floating-point precision."""
    hulls = shapely.convex_hull([b.footprint for b in buildings])
    xy, owner = shapely.get_coordinates(hulls, return_index=True)
    counts = np.bincount(owner, minlength=len(buildings))
    # Polygon rings repeat their first vertex last; a valid footprint's hull is a polygon, but
    # a degenerate hull (a line) has no repeat and loses nothing.
    closed = shapely.get_type_id(hulls) == shapely.GeometryType.POLYGON
    keep = np.ones(len(xy), dtype=bool)
    keep[np.cumsum(counts)[closed] - 1] = False
    xy, owner = xy[keep], owner[keep]
    counts -= closed
    starts = np.cumsum(counts) - counts
    origin = np.add.reduceat(xy, starts, axis=0) / counts[:, None]
    return _Hulls(xy - origin[owner], owner, starts, origin)


def _inertia_frame(hulls: _Hulls, r: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Centroid (N x 2, relative to the origin), unit major principal axis (N x 2) and the
    aspect ratio of the inertia ellipse (N, >= 1) of each hull grown by `r`, the grown hull
    approximated by replacing each corner's arc of radius `r` with the two chords through its
    ends and its midpoint."""
    points, owner, starts = hulls.points, hulls.owner, hulls.starts
    ends = np.append(starts[1:], len(points))
    following = np.arange(1, len(points) + 1)
    following[ends - 1] = starts
    edge = points[following] - points
    # Outward unit normals of the edges leaving each vertex, whichever way the hull turns.
    turn = np.add.reduceat(_cross(points, points[following]), starts)
    side = np.where(turn < 0.0, -1.0, 1.0)[owner]
    length = np.hypot(edge[:, 0], edge[:, 1])
    normal = (
        np.column_stack((edge[:, 1], -edge[:, 0]))
        * (side / np.where(length > 0, length, 1))[:, None]
    )
    preceding = np.empty_like(following)
    preceding[following] = np.arange(len(points))
    bisector = normal + normal[preceding]
    bisector_length = np.hypot(bisector[:, 0], bisector[:, 1])
    bisector /= np.where(bisector_length > 0, bisector_length, 1.0)[:, None]
    grown = (
        points[:, None, :] + r * np.stack((normal[preceding], bisector, normal), axis=1)
    ).reshape(-1, 2)
    grown_starts = 3 * starts
    grown_following = np.arange(1, len(grown) + 1)
    grown_following[3 * ends - 1] = grown_starts
    x0, y0 = grown[:, 0], grown[:, 1]
    x1, y1 = grown[grown_following, 0], grown[grown_following, 1]
    cross = _cross(grown, grown[grown_following])

    def integral(values: FloatArray) -> FloatArray:  # polygon integrals, by Green's theorem
        result: FloatArray = np.add.reduceat(values * cross, grown_starts)
        return result

    area = integral(np.ones(len(grown))) / 2.0
    cx = integral(x0 + x1) / (6.0 * area)
    cy = integral(y0 + y1) / (6.0 * area)
    ixx = integral(x0 * x0 + x0 * x1 + x1 * x1) / (12.0 * area) - cx * cx
    iyy = integral(y0 * y0 + y0 * y1 + y1 * y1) / (12.0 * area) - cy * cy
    ixy = integral(x0 * y1 + 2.0 * x0 * y0 + 2.0 * x1 * y1 + x1 * y0) / (24.0 * area) - cx * cy
    # Major eigenvector of [[ixx, ixy], [ixy, iyy]] from the double angle, without
    # trigonometry (so no vectorised sin/cos whose last bit could depend on the batch); an
    # isotropic hull (a square, a cylinder) takes the x axis.
    spread = np.hypot(ixx - iyy, 2.0 * ixy)
    isotropic = spread == 0.0
    cos_2 = np.clip(
        np.where(isotropic, 1.0, ixx - iyy) / np.where(isotropic, 1.0, spread), -1.0, 1.0
    )
    sin_2_sign = np.where(isotropic, 0.0, ixy)  # sin(2 phi) has the sign of ixy
    axis = np.column_stack(
        (np.sqrt((1.0 + cos_2) / 2.0), np.copysign(np.sqrt((1.0 - cos_2) / 2.0), sin_2_sign))
    )
    aspect = np.sqrt((ixx + iyy + spread) / (ixx + iyy - spread))
    return np.column_stack((cx, cy)), axis, aspect


def _semi_axes(
    hulls: _Hulls, center: FloatArray, axis: FloatArray, aspect: FloatArray, r: float
) -> tuple[FloatArray, FloatArray]:
    """Semi-axes along and across `axis` of the smallest ellipse centred at `center` whose
    support covers the grown hull's in the sampled directions (step 3 of the module
    docstring).

    The directions are sampled evenly after stretching the frame's second axis by `aspect`,
    which makes the inertia ellipse a circle: an elongated ellipse turns its normal through
    most of a quarter turn near the end of its minor axis, where directions even in the
    unstretched frame would be far too sparse. Stretching is linear, so the grown hull's
    support in the stretched frame is still exact: the hull's plus r |(cos, aspect sin)|."""
    offset = hulls.points - center[hulls.owner]
    direction = axis[hulls.owner]
    stretch = aspect[:, None]
    along = np.abs(offset[:, 0] * direction[:, 0] + offset[:, 1] * direction[:, 1])
    across = np.abs(offset[:, 1] * direction[:, 0] - offset[:, 0] * direction[:, 1])
    across *= aspect[hulls.owner]
    # The support of the stretched grown hull, maximised over the four directions the
    # ellipse's symmetry makes equivalent: max over vertices of |u| cos + |v| sin, plus the
    # stretched disc's.
    support = np.maximum.reduceat(
        along[:, None] * _COS + across[:, None] * _SIN, hulls.starts, axis=0
    ) + r * np.hypot(_COS, stretch * _SIN)
    need = support * support  # N x D: A cos^2 + B sin^2 >= need in each direction
    cos2, sin2 = _COS * _COS, _SIN * _SIN
    first, second = need[:, _FIRST], need[:, _SECOND]
    a2 = (first * sin2[_SECOND] - second * sin2[_FIRST]) / _PAIR_DET
    b2 = (second * cos2[_FIRST] - first * cos2[_SECOND]) / _PAIR_DET
    valid = (a2 > 0.0) & (b2 > 0.0)
    a2, b2 = np.where(valid, a2, 1.0), np.where(valid, b2, 1.0)
    # Each pair's ellipse grown (in area, not shape) until it meets every constraint.
    growth = np.max(need[:, None, :] / (a2[:, :, None] * cos2 + b2[:, :, None] * sin2), axis=2)
    area = np.where(valid, growth * np.sqrt(a2 * b2), np.inf)
    best = np.argmin(area, axis=1)
    rows = np.arange(len(best))
    fit = growth[rows, best]
    return np.sqrt(fit * a2[rows, best]), np.sqrt(fit * b2[rows, best]) / aspect


def _rescale(
    hulls: _Hulls,
    center: FloatArray,
    semi_major: FloatArray,
    semi_minor: FloatArray,
    cos_a: FloatArray,
    sin_a: FloatArray,
    r: float,
) -> FloatArray:
    """The factor by which to grow each ellipse about its centre so that it contains the
    polygons circumscribing the discs of radius `r` around its hull's vertices, with the
    round-off guard (step 4 of the module docstring).

    The polygons are aligned with the ellipse's axes (any rotation circumscribes the disc as
    well), so in the ellipse's frame they are symmetric about both axes like the ellipse: the
    vertex of a polygon furthest out lies in the quadrant facing away from the centre, and only
    that quadrant's vertices are evaluated, at |u| + cos and |v| + sin.
    """
    owner = hulls.owner
    offset = hulls.points - center[owner]
    c, s = cos_a[owner], sin_a[owner]
    along = np.abs(offset[:, 0] * c + offset[:, 1] * s)[:, None]
    across = np.abs(offset[:, 1] * c - offset[:, 0] * s)[:, None]
    u = (along + r * _QUARTER_RING[:, 0]) / semi_major[owner, None]  # V x sides / 4
    v = (across + r * _QUARTER_RING[:, 1]) / semi_minor[owner, None]
    worst = np.maximum.reduceat((u * u + v * v).max(axis=1), hulls.starts)
    result: FloatArray = np.sqrt(worst) * (1.0 + _ROUNDOFF)
    return result


def _cross(p: FloatArray, q: FloatArray) -> FloatArray:
    result: FloatArray = p[:, 0] * q[:, 1] - p[:, 1] * q[:, 0]
    return result


def _half_turn(angle: float) -> float:
    """An axis angle folded into (-pi/2, pi/2]."""
    if angle <= -math.pi / 2:
        return angle + math.pi
    if angle > math.pi / 2:
        return angle - math.pi
    return angle
