"""The independent verifier: measures a sampled path against the real buildings.

It judges safety against prisms (each footprint extruded from the ground, or from a raised
building's floor, to its roof; a keep-out volume from its floor to its ceiling), never the
planner's envelopes, and shares no code with `core.airspace.envelope`, so a mistake in the planner's
geometry cannot hide itself. It uses exact shapely distances: the distance from a point to the
prism F x [f, h] is exactly hypot(dh, dv), with dh the 2D distance to the footprint F (0
inside it, the distance to a courtyard's wall inside a hole) and dv = max(0, z - h, f - z) (a
building on the ground has f = -inf: nothing under the ground is free). Keep-out volumes are
kept out of by the safety distance r exactly as buildings are (the flown path is a tube of
radius r), and reported apart (`min_volume_clearance_m`).

A second check on a different engine, `core.verify_fcl` (python-fcl: convex pieces and swept
capsules), judges the same paths; every path leaving the core passes both.

Least clearance along the POLYLINE, not only at its samples, as a certified lower bound:
each segment is cut into pieces of at most `spacing_m` and each piece gets the larger of two
lower bounds of its distance to a prism:
- For any closed set S, g(t) = dist(p(t), S)^2 - t^2 is concave along a unit-speed line
  (dist^2 - |p|^2 is a minimum of affine functions of p), so on a piece of length s with end
  distances d0, d1, dist(t)^2 >= d0^2 + (t / s)(d1^2 - d0^2) - t (s - t); its minimum over
  [0, s] is at most about s^2 / (8 d) below the truth (1.6 mm at d = 5 m, s = 0.25 m), far
  tighter than the Lipschitz bound min(d) - s / 2.
- hypot(exact 2D distance from the piece to the footprint, least dv at its ends): exact for
  level flight (beside a wall, over a roof) and for vertical flight.
A bound is never above the truth, so a path reported at >= r is at >= r everywhere. A planner
should still keep a small margin over r on climbing or descending pieces near a roof edge.

Only buildings near the path are touched: the dense points are grouped in chunks of a few
metres, an STRtree gives the buildings whose bounding box is within the search radius of a
chunk's box, and a cheap box-to-box lower bound orders the (chunk, building) pairs. Exact
distances are computed pair by pair in that order, and the search stops as soon as the next
pair's lower bound is no better than the best clearance found, so the cost grows with the
number of buildings close to the path's tightest spots, not with the size of the city.
Points further than `search_radius_m` (default 50 m) from every building report that radius.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import shapely

from core.model import (
    Building,
    ClearanceReport,
    FloatArray,
    KeepOutVolume,
    PlanningParams,
    Vehicle,
    check_deadline,
)

SEARCH_RADIUS_M = 50.0
"""Clearances are measured up to this distance; a path further from every building reports
this value (and no nearest building)."""

SPACING_M = 0.25
"""Longest piece the polyline is cut into for the clearance bound."""

VERTICAL_STEP_M = 1e-6
"""A step whose horizontal length is below this is vertical (take-off, landing)."""

PITCH_TOLERANCE_DEG = 0.1
"""Slack on pitch limits in `violations`, for rounding in the sampled path."""

ALTITUDE_TOLERANCE_M = 1e-6
"""Slack on the altitude limits in `violations`, for rounding (a ground start at z = 0)."""

_CHUNK_POINTS = 32
"""Dense points per chunk of the broad phase (8 m of path at 0.25 m spacing)."""

_WINDOW_SAMPLES = 8192
"""Samples measured between two deadline checks of the clearance search (tens of ms)."""

_FIRST_BATCH_PAIRS = 8
_MAX_BATCH_PAIRS = 4096
"""(chunk, building) pairs measured in the first batch; each later batch doubles, up to the
most measured between two deadline checks (some tens of milliseconds)."""


class PrismSet:
    """Buildings (or keep-out volumes) as prisms with a spatial index over their footprints,
    built once per set of buildings and reused for every path verified against it, from many
    threads at once: it is only read (exact distances and STRtree queries, which prepare
    nothing shared; the footprints must never be prepared, see `core.airspace.prepared`).

    `floors_m` is each prism's floor (-inf for a building on the ground), `heights_m` its top
    (a volume's ceiling, `math.inf` when unlimited)."""

    def __init__(
        self, buildings: Sequence[Building] = (), *, volumes: Sequence[KeepOutVolume] = ()
    ) -> None:
        self.buildings: tuple[Building, ...] = tuple(buildings)
        self.volumes: tuple[KeepOutVolume, ...] = tuple(volumes)
        self.ids: tuple[str, ...] = tuple(b.id for b in self.buildings) + tuple(
            v.id for v in self.volumes
        )
        self.footprints = np.array(
            [b.footprint for b in self.buildings] + [v.footprint for v in self.volumes],
            dtype=object,
        )
        self.floors_m: FloatArray = np.array(
            [b.min_height_m if b.min_height_m > 0 else -math.inf for b in self.buildings]
            + [v.floor_m if v.floor_m > 0 else -math.inf for v in self.volumes],
            dtype=float,
        )
        self.heights_m: FloatArray = np.array(
            [b.height_m for b in self.buildings] + [v.ceiling_m for v in self.volumes],
            dtype=float,
        )
        self.bounds: FloatArray = shapely.bounds(self.footprints).reshape(-1, 4)
        self.tree = shapely.STRtree(self.footprints)

    def __len__(self) -> int:
        return len(self.ids)


def verify_path(
    samples: FloatArray,
    prisms: PrismSet,
    *,
    vertical_ends: bool,
    search_radius_m: float = SEARCH_RADIUS_M,
    spacing_m: float = SPACING_M,
    volumes: Sequence[KeepOutVolume] = (),
    deadline: float = math.inf,
) -> ClearanceReport:
    """Measure the polyline through `samples` ((N, 3) x, y, z; N >= 1) against `prisms`, and
    against the keep-out `volumes` (restriction airspace active while it is flown).

    With `vertical_ends`, the purely vertical steps at the start and end (vertical take-off
    and landing) are left out of the pitch range and the vertical curvature; without it they
    count as 90-degree pitch like any other step. A path with no non-vertical step reports a
    pitch range of 0.

    The planner passes its `deadline` (time.monotonic): the clearance search checks it before
    every batch of exact distances and raises `PlanningTimeoutError` past it.
    """
    points = np.asarray(samples, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
        raise ValueError(f"samples must have shape (N, 3) with N >= 1, got {points.shape}")
    if not np.isfinite(points).all():
        raise ValueError("samples must be finite")
    if not (search_radius_m > 0 and spacing_m > 0):
        raise ValueError("search_radius_m and spacing_m must be > 0")
    points = _without_repeats(points)
    clearance, nearest = _windowed(points, prisms, search_radius_m, spacing_m, deadline)
    volume_clearance, volume_id = (
        _windowed(points, PrismSet(volumes=volumes), search_radius_m, spacing_m, deadline)
        if volumes
        else (math.inf, None)
    )
    check_deadline(deadline, "verifying the path")
    horizontal, vertical, pitch_min, pitch_max = _shape(points, vertical_ends)
    return ClearanceReport(
        min_clearance_m=clearance,
        nearest_building_id=nearest,
        max_horizontal_curvature_per_m=horizontal,
        max_vertical_curvature_per_m=vertical,
        min_pitch_deg=pitch_min,
        max_pitch_deg=pitch_max,
        min_altitude_m=float(points[:, 2].min()),
        max_altitude_m=float(points[:, 2].max()),
        min_volume_clearance_m=volume_clearance,
        nearest_volume_id=volume_id,
    )


def violations(
    report: ClearanceReport,
    vehicle: Vehicle,
    params: PlanningParams,
    *,
    curvature_tolerance: float = 0.05,
) -> list[str]:
    """The limits `report` breaks, in words; an empty list means the path is acceptable.

    Curvature is measured from samples (turning angle over step length), which slightly
    overestimates a true arc's curvature, hence the relative `curvature_tolerance`.
    """
    found: list[str] = []
    r = params.safety_distance_m
    if report.min_clearance_m < r:
        found.append(
            f"clearance {report.min_clearance_m:.3f} m to building "
            f"{report.nearest_building_id!r} is under the safety distance {r} m"
        )
    if report.min_volume_clearance_m < r:
        found.append(
            f"clearance {report.min_volume_clearance_m:.3f} m to keep-out volume "
            f"{report.nearest_volume_id!r} is under the safety distance {r} m"
        )
    horizontal_limit = (1.0 + curvature_tolerance) / vehicle.min_turn_radius_m
    if report.max_horizontal_curvature_per_m > horizontal_limit:
        found.append(
            f"horizontal curvature {report.max_horizontal_curvature_per_m:.4f} /m exceeds "
            f"1/{vehicle.min_turn_radius_m} m (+{curvature_tolerance:.0%})"
        )
    vertical_limit = (1.0 + curvature_tolerance) / vehicle.min_vertical_radius_m
    if report.max_vertical_curvature_per_m > vertical_limit:
        found.append(
            f"vertical curvature {report.max_vertical_curvature_per_m:.4f} /m exceeds "
            f"1/{vehicle.min_vertical_radius_m} m (+{curvature_tolerance:.0%})"
        )
    if report.max_pitch_deg > vehicle.max_climb_deg + PITCH_TOLERANCE_DEG:
        found.append(f"climb of {report.max_pitch_deg:.2f} deg exceeds {vehicle.max_climb_deg} deg")
    if report.min_pitch_deg < -vehicle.max_descent_deg - PITCH_TOLERANCE_DEG:
        found.append(
            f"descent of {-report.min_pitch_deg:.2f} deg exceeds {vehicle.max_descent_deg} deg"
        )
    if report.max_altitude_m > params.max_altitude_m + ALTITUDE_TOLERANCE_M:
        found.append(
            f"altitude {report.max_altitude_m:.2f} m is above the maximum {params.max_altitude_m} m"
        )
    if report.min_altitude_m < -ALTITUDE_TOLERANCE_M:
        found.append(f"altitude {report.min_altitude_m:.2f} m is below the ground")
    return found


def _without_repeats(points: FloatArray) -> FloatArray:
    """Drop samples equal to their predecessor: zero-length steps have no direction."""
    moved = np.any(points[1:] != points[:-1], axis=1)
    result: FloatArray = points[np.concatenate(([True], moved))]
    return result


def _densify(points: FloatArray, spacing_m: float) -> tuple[FloatArray, FloatArray]:
    """Points along the polyline at most `spacing_m` apart (all samples included) and the
    length of each piece between consecutive dense points."""
    steps = np.diff(points, axis=0)
    lengths = np.linalg.norm(steps, axis=1)
    pieces = np.maximum(np.ceil(lengths / spacing_m).astype(np.int64), 1)
    step_of_piece = np.repeat(np.arange(len(steps)), pieces)
    first_piece = np.cumsum(pieces) - pieces
    fraction = (np.arange(len(step_of_piece)) - first_piece[step_of_piece]) / pieces[step_of_piece]
    dense = points[step_of_piece] + fraction[:, None] * steps[step_of_piece]
    dense = np.vstack((dense, points[-1:]))
    piece_length: FloatArray = lengths[step_of_piece] / pieces[step_of_piece]
    return dense, piece_length


def _windowed(
    points: FloatArray, prisms: PrismSet, radius: float, spacing_m: float, deadline: float
) -> tuple[float, str | None]:
    """`_least_clearance` window by window (each shares its first sample with the previous
    one's last, so the polyline is covered exactly), the deadline checked before each."""
    clearance, nearest = radius, None
    for first in range(0, max(len(points) - 1, 1), _WINDOW_SAMPLES):
        window = points[first : first + _WINDOW_SAMPLES + 1]
        found = _least_clearance(window, prisms, radius, spacing_m, deadline)
        if found[0] < clearance:
            clearance, nearest = found
    return clearance, nearest


def _least_clearance(
    points: FloatArray, prisms: PrismSet, radius: float, spacing_m: float, deadline: float
) -> tuple[float, str | None]:
    """Certified lower bound of the polyline's distance to the prisms, capped at `radius`, and
    the building it was found against (branch and bound, see the module docstring)."""
    if len(prisms) == 0:
        return radius, None
    check_deadline(deadline, "verifying the path")
    dense, piece_length = _densify(points, spacing_m)
    last = len(dense) - 1
    starts = np.arange(0, max(last, 1), _CHUNK_POINTS)
    ends = np.minimum(starts + _CHUNK_POINTS, last)  # inclusive: chunks share their end point
    low = np.minimum(np.minimum.reduceat(dense, starts, axis=0), dense[ends])
    high = np.maximum(np.maximum.reduceat(dense, starts, axis=0), dense[ends])
    boxes = shapely.box(
        low[:, 0] - radius, low[:, 1] - radius, high[:, 0] + radius, high[:, 1] + radius
    )
    check_deadline(deadline, "verifying the path")
    chunk, building = prisms.tree.query(boxes)
    bounds = prisms.bounds[building]
    dx = np.maximum.reduce(
        [bounds[:, 0] - high[chunk, 0], low[chunk, 0] - bounds[:, 2], np.zeros(len(chunk))]
    )
    dy = np.maximum.reduce(
        [bounds[:, 1] - high[chunk, 1], low[chunk, 1] - bounds[:, 3], np.zeros(len(chunk))]
    )
    dz = np.maximum.reduce(
        [
            low[chunk, 2] - prisms.heights_m[building],
            prisms.floors_m[building] - high[chunk, 2],
            np.zeros(len(chunk)),
        ]
    )
    lower = np.sqrt(dx * dx + dy * dy + dz * dz)
    order = np.argsort(lower, kind="stable")
    chunk, building, lower = chunk[order], building[order], lower[order]

    best, best_index = radius, -1
    position, batch = 0, _FIRST_BATCH_PAIRS
    while position < len(lower) and lower[position] < best:
        check_deadline(deadline, "verifying the path")
        stop = min(position + batch, int(np.searchsorted(lower, best, side="left")))
        value, index = _pairs_bound(
            dense,
            piece_length,
            starts[chunk[position:stop]],
            ends[chunk[position:stop]],
            building[position:stop],
            prisms,
        )
        if value < best:
            best, best_index = value, index
        position, batch = stop, min(2 * batch, _MAX_BATCH_PAIRS)
    return best, (prisms.ids[best_index] if best_index >= 0 else None)


def _pairs_bound(
    dense: FloatArray,
    piece_length: FloatArray,
    first: np.ndarray,
    last: np.ndarray,
    building: np.ndarray,
    prisms: PrismSet,
) -> tuple[float, int]:
    """Least clearance bound over (chunk, building) pairs, given as each chunk's first and last
    dense point, and the building attaining it."""
    counts = last - first + 1
    pair = np.repeat(np.arange(len(counts)), counts)
    index = first[pair] + np.arange(len(pair)) - (np.cumsum(counts) - counts)[pair]
    owner = building[pair]
    xyz = dense[index]
    dh = shapely.distance(shapely.points(xyz[:, :2]), prisms.footprints[owner])
    dv = np.maximum.reduce(
        [
            xyz[:, 2] - prisms.heights_m[owner],
            prisms.floors_m[owner] - xyz[:, 2],
            np.zeros(len(xyz)),
        ]
    )
    squared = dh * dh + dv * dv
    # Pieces joining consecutive dense points of the same pair; two lower bounds each.
    inner = pair[1:] == pair[:-1]
    piece_owner = owner[:-1][inner]
    d0, d1 = squared[:-1][inner], squared[1:][inner]
    s = piece_length[index[:-1][inner]]
    # A piece too short to divide by is as close as its nearer end.
    tiny = s < 1e-9
    s_safe = np.where(tiny, 1.0, s)
    t = np.clip(0.5 * (s_safe - (d1 - d0) / s_safe), 0.0, s_safe)
    concave = np.where(tiny, np.minimum(d0, d1), d0 + t * (d1 - d0) / s_safe - t * (s_safe - t))
    # Exact horizontal distance of the piece and the least height over the roof or under the
    # floor along it (0 where its height range meets the prism's): exact for level and
    # vertical flight.
    ends = np.stack((xyz[:-1, :2][inner], xyz[1:, :2][inner]), axis=1)
    dh_piece = shapely.distance(shapely.linestrings(ends), prisms.footprints[piece_owner])
    z0, z1 = xyz[:-1, 2][inner], xyz[1:, 2][inner]
    dv_piece = np.maximum.reduce(
        [
            np.minimum(z0, z1) - prisms.heights_m[piece_owner],
            prisms.floors_m[piece_owner] - np.maximum(z0, z1),
            np.zeros(len(z0)),
        ]
    )
    separate = dh_piece * dh_piece + dv_piece * dv_piece
    # A NaN must never pass for clearance: count it as touching.
    candidates = np.nan_to_num(np.concatenate((squared, np.maximum(concave, separate))), nan=0.0)
    owners = np.concatenate((owner, piece_owner))
    k = int(np.argmin(candidates))
    return math.sqrt(max(float(candidates[k]), 0.0)), int(owners[k])


def _shape(points: FloatArray, vertical_ends: bool) -> tuple[float, float, float, float]:
    """Maximum horizontal and vertical curvature (1/m) and pitch range (degrees) of the
    sampled path, from its steps (see `verify_path` for the vertical ends)."""
    steps = np.diff(points, axis=0)
    horizontal = np.hypot(steps[:, 0], steps[:, 1])
    vertical = horizontal < VERTICAL_STEP_M
    if vertical_ends and not vertical.all():
        flying = np.flatnonzero(~vertical)
        steps = steps[flying[0] : flying[-1] + 1]
        horizontal = horizontal[flying[0] : flying[-1] + 1]
        vertical = vertical[flying[0] : flying[-1] + 1]
    elif vertical_ends:
        steps, horizontal, vertical = steps[:0], horizontal[:0], vertical[:0]

    level = steps[~vertical, :2]
    level_length = horizontal[~vertical]
    turn = np.arctan2(
        level[:-1, 0] * level[1:, 1] - level[:-1, 1] * level[1:, 0],
        np.einsum("ij,ij->i", level[:-1], level[1:]),
    )
    horizontal_curvature = np.abs(turn) / (0.5 * (level_length[:-1] + level_length[1:]))

    pitch = np.arctan2(steps[:, 2], horizontal)
    length = np.linalg.norm(steps, axis=1)
    vertical_curvature = np.abs(np.diff(pitch)) / (0.5 * (length[:-1] + length[1:]))

    def peak(values: np.ndarray) -> float:
        # A NaN (a step too short to measure) must read as a violation, never as a pass.
        return float(np.nan_to_num(values, nan=np.inf).max()) if len(values) else 0.0

    pitch_deg = np.degrees(pitch)
    return (
        peak(horizontal_curvature),
        peak(vertical_curvature),
        float(pitch_deg.min()) if len(pitch_deg) else 0.0,
        peak(pitch_deg),
    )
