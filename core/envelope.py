"""Elliptic envelopes around buildings (seed paper, Section 3.2, corrected).

The paper takes a footprint's half-length and half-width as semi-axes and adds the safety
distance `r` to both. That ellipse does not even contain a 100 m x 10 m block (its corners stick
out), and adding `r` to semi-axes is not growing the ellipse by `r` (see ../shared/NOTES.md).
Here the ellipse encloses the footprint grown by `r` (its Minkowski sum with a disc of radius
`r`), so any point outside the ellipse is horizontally more than `r` from the building:

1. Take the footprint's convex hull (holes and separate parts cannot matter to a convex
   envelope).
2. Grow it by `r` exactly: the grown hull is the convex hull of discs of radius `r` around the
   hull's vertices. Each disc is replaced by a regular polygon that CIRCUMSCRIBES it (vertices
   at `r / cos(pi / n)`). shapely's `buffer` would not do: its arcs are chords whose vertices
   lie on the circle, so its polygon lies slightly inside the true grown set.
3. Fit the minimum-area enclosing ellipse to the grown hull's extreme points in a few
   directions with Khachiyan's algorithm (with Todd-Yildirim away steps, which converge much
   faster), then rescale it about its centre so that every vertex of the circumscribing
   polygons lies inside.
   Because the ellipse is convex and contains every vertex of a polygon, it contains the
   polygon, hence the grown hull.

The envelope is the planner's approximation only; safety is judged against the real prisms by
`core.verify`, which shares no code with this module.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import shapely

from core.model import Building, FloatArray

_FIT_DIRECTIONS = 32
"""Directions in which extreme points of the grown hull are taken to fit the ellipse to: few
points keep the fit cheap; they only shape it, the rescale below makes it safe."""

_CHECK_DISC_SIDES = 64
"""Sides of the circumscribing polygons the ellipse is rescaled to contain (safety): a side
64-gon exceeds the disc by at most r * (1 / cos(pi / 64) - 1), about 0.12 % of r."""

_KHACHIYAN_TOLERANCE = 1e-2
"""Khachiyan stops when every fitted point's level is within this relative amount of the
optimum's: the ellipse's area is then within 1 % of the minimum for the fitted points
(Khachiyan's bound (1 + tol)^(d/2), d = 2); tighter costs many more iterations."""

_KHACHIYAN_MAX_ITERATIONS = 2000

_ROUNDOFF = 1e-9
"""Relative growth after the exact rescale, so rounding cannot put a checked point outside."""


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
        u = (dx * cos_a + dy * sin_a) / self.semi_major_m
        v = (dy * cos_a - dx * sin_a) / self.semi_minor_m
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


def fit_envelope(building: Building, safety_distance_m: float) -> Envelope:
    """The smallest practical ellipse enclosing `building`'s footprint grown by the safety
    distance (see the module docstring for the construction and why)."""
    r = float(safety_distance_m)
    if not (math.isfinite(r) and r > 0):
        raise ValueError(f"safety_distance_m must be finite and > 0, got {safety_distance_m!r}")
    hull = shapely.get_coordinates(building.footprint.convex_hull)
    # Work about the hull's mean: real cities have coordinates of 1e5 m, which would cost the
    # fit most of its floating-point precision.
    origin = hull.mean(axis=0)
    hull = np.unique(hull - origin, axis=0)
    fit_points = _extreme_points(hull, r, _FIT_DIRECTIONS)
    center, shape = _min_area_ellipse(fit_points)
    check_points = _circumscribed_discs(hull, r, _CHECK_DISC_SIDES) + origin
    semi_major, semi_minor, angle = _axes(shape)
    envelope = Envelope(
        building_id=building.id,
        center_x_m=float(center[0] + origin[0]),
        center_y_m=float(center[1] + origin[1]),
        semi_major_m=semi_major,
        semi_minor_m=semi_minor,
        angle_rad=angle,
        roof_m=float(building.height_m),
        safety_distance_m=r,
    )
    # Rescale in the final parameterisation, so the containment guarantee holds for exactly
    # the numbers callers will use.
    worst = float(envelope.quadratic_form(check_points[:, 0], check_points[:, 1]).max())
    scale = math.sqrt(worst) * (1.0 + _ROUNDOFF)
    return replace(envelope, semi_major_m=semi_major * scale, semi_minor_m=semi_minor * scale)


def _extreme_points(hull: FloatArray, radius: float, directions: int) -> FloatArray:
    """The points of the hull grown by `radius` that are furthest in `directions` evenly spread
    directions: boundary points of the true grown set, so their ellipse is never too large."""
    angles = np.arange(directions) * (2.0 * math.pi / directions)
    unit = np.column_stack((np.cos(angles), np.sin(angles)))
    furthest = np.argmax(hull @ unit.T, axis=0)
    return np.unique(hull[furthest] + radius * unit, axis=0)


def _circumscribed_discs(hull: FloatArray, radius: float, sides: int) -> FloatArray:
    """Vertices of regular `sides`-gons circumscribing discs of `radius` around each hull
    vertex. Their convex hull contains the hull grown by `radius`, so an ellipse containing
    all of them contains the grown hull."""
    angles = (np.arange(sides) + 0.5) * (2.0 * math.pi / sides)
    ring = (radius / math.cos(math.pi / sides)) * np.column_stack((np.cos(angles), np.sin(angles)))
    result: FloatArray = (hull[:, None, :] + ring[None, :, :]).reshape(-1, 2)
    return result


def _min_area_ellipse(points: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Centre c and shape matrix A of the (near) minimum-area ellipse (p - c)^T A (p - c) <= 1
    around `points` (K x 2, spanning the plane).

    Khachiyan's barycentric coordinate ascent on the dual (D-optimal design), with Todd-Yildirim
    away steps: each iteration moves weight towards the point furthest outside the current
    ellipse, or away from the supporting point most inside it, whichever violates optimality
    more. The moment matrix changes by a rank-one term per step, so its inverse and the
    points' levels are updated in closed form (Sherman-Morrison) instead of re-inverted. The
    result is approximate; the caller rescales it to contain the points exactly.
    """
    count, dim = points.shape
    lifted = np.column_stack((points, np.ones(count)))  # K x 3
    weights = _initial_weights(points)
    inverse = np.linalg.inv((lifted * weights[:, None]).T @ lifted)
    level = np.einsum("ij,jk,ik->i", lifted, inverse, lifted)
    target = dim + 1.0
    for _ in range(_KHACHIYAN_MAX_ITERATIONS):
        far = int(np.argmax(level))
        if level[far] <= target * (1.0 + _KHACHIYAN_TOLERANCE):
            break  # the ellipse grown by this factor contains all points: near-optimal
        near = int(np.argmin(np.where(weights > 0.0, level, np.inf)))
        if level[far] - target >= target - level[near]:
            index = far
            step = (level[far] - target) / (target * (level[far] - 1.0))
        else:
            index = near
            step = (level[near] - target) / (target * (level[near] - 1.0))
            step = max(step, -weights[near] / (1.0 - weights[near]))
        # M' = (1 - step) M + step q q^T, so M'^-1 follows from Sherman-Morrison.
        column = inverse @ lifted[index]
        denominator = (1.0 - step) + step * level[index]
        cross = lifted @ column
        level = (level - step * cross * cross / denominator) / (1.0 - step)
        inverse = (inverse - step * np.outer(column, column) / denominator) / (1.0 - step)
        weights *= 1.0 - step
        weights[index] += step
        np.maximum(weights, 0.0, out=weights)
    center = weights @ points
    scatter = (points * weights[:, None]).T @ points - np.outer(center, center)
    shape: FloatArray = np.linalg.inv(scatter) / dim
    return center, shape


def _initial_weights(points: FloatArray) -> FloatArray:
    """Kumar-Yildirim start: equal weight on the extreme points along the coordinate and
    principal axes, which already span the set's extent; converges far faster than uniform
    weights on every point."""
    centred = points - points.mean(axis=0)
    principal = np.linalg.svd(centred, full_matrices=False)[2]
    directions = np.vstack((np.eye(2), principal))
    projections = points @ directions.T
    chosen = np.unique(np.concatenate((projections.argmax(axis=0), projections.argmin(axis=0))))
    weights = np.zeros(len(points))
    weights[chosen] = 1.0 / len(chosen)
    return weights


def _axes(shape: FloatArray) -> tuple[float, float, float]:
    """Semi-major, semi-minor axis and major-axis angle in (-pi/2, pi/2] of the ellipse
    x^T shape x <= 1."""
    eigenvalues, eigenvectors = np.linalg.eigh(shape)  # ascending: smallest is the major axis
    semi_major = 1.0 / math.sqrt(eigenvalues[0])
    semi_minor = 1.0 / math.sqrt(eigenvalues[1])
    direction = eigenvectors[:, 0]
    angle = math.atan2(direction[1], direction[0])
    if angle <= -math.pi / 2:
        angle += math.pi
    elif angle > math.pi / 2:
        angle -= math.pi
    return semi_major, semi_minor, angle
