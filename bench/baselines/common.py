"""What every baseline shares: the planner interface, the way a waypoint polyline is made
flyable, and the checks a path must pass before it may be counted.

The comparison is only fair if every planner is judged by the same rules, so nothing here
trusts a planner: a baseline hands back samples, and `judge` runs the project's independent
verifier on them (clearance to the real prisms, curvature, pitch, ceiling). A planner that cannot
produce a path returns None; a path that fails `judge` is a failure too.

Airspace rule shared by the baselines: between take-off and landing they fly in the band from
the cruise altitude to the ceiling, as 3DE-PP does (the paper's "constraints of cruise
altitude"). Without it a baseline could undercut every envelope-based planner by flying low
among the buildings, which is not the problem the paper poses.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from core.airspace.obstacles import EnvelopeLayer, ObstacleIndex
from core.leg.flyable import flyable_samples
from core.model import FloatArray, PlanningParams, Vehicle
from core.verify import verify_path, violations

Point3 = tuple[float, float, float]

Planner = Callable[
    [Sequence[float], Sequence[float], ObstacleIndex, Vehicle, PlanningParams, float],
    "FloatArray | None",
]
"""planner(start, goal, index, vehicle, params, budget_s) -> (N, 3) samples or None."""

CLIMB_FRACTION = 0.9
"""Baselines climb out and glide in on straight slopes at this share of the pitch limit: the
vertical Dubins arcs at either end of a slope need a little room below the limit."""

TOP_MARGIN_M = 1.0
"""Extra height over an envelope's top (on top of the hard margin) a path must keep."""


def hard_margin(params: PlanningParams) -> float:
    """The margin every sample keeps outside an envelope, as in `core.leg.planner`: it covers
    the chord between samples `sample_step_m` apart."""
    return 0.5 + 0.25 * params.sample_step_m


def climb_slope(vehicle: Vehicle) -> float:
    """Height gained per horizontal metre on a baseline's climb-out (and lost on its glide)."""
    return math.tan(CLIMB_FRACTION * min(vehicle.max_climb_rad, vehicle.max_descent_rad))


def air_ends(
    start: Sequence[float],
    goal: Sequence[float],
    altitude_m: float,
    vehicle: Vehicle,
    layer: EnvelopeLayer | None = None,
    grow_m: float = 0.0,
    top_m: float = 0.0,
) -> tuple[Point3, Point3]:
    """Where a straight climb from `start` towards `goal` reaches `altitude_m`, and where the
    straight glide to `goal` must begin. Baselines plan between these two points. When `layer`
    is given and a slope would cross an envelope (grown by `grow_m`), that end climbs (or
    descends) in a helix over its own point instead, as a fixed-wing aircraft with no room
    would; the Dubins fit then turns the vertical step into loops."""
    sx, sy, sz = (float(v) for v in start[:3])
    gx, gy, gz = (float(v) for v in goal[:3])
    d = math.hypot(gx - sx, gy - sy)
    ux, uy = ((gx - sx) / d, (gy - sy) / d) if d > 1e-9 else (1.0, 0.0)
    slope = climb_slope(vehicle)
    run_up = max(altitude_m - sz, 0.0) / slope
    run_down = max(altitude_m - gz, 0.0) / slope
    a = (sx + ux * run_up, sy + uy * run_up, altitude_m)
    b = (gx - ux * run_down, gy - uy * run_down, altitude_m)
    if layer is not None:
        if not (
            point_free(layer, a, grow_m, top_m)
            and segment_free(layer, (sx, sy, sz), a, grow_m, top_m)
        ):
            a = (sx, sy, altitude_m)
        if not (
            point_free(layer, b, grow_m, top_m)
            and segment_free(layer, b, (gx, gy, gz), grow_m, top_m)
        ):
            b = (gx, gy, altitude_m)
    return a, b


def segment_free(
    layer: EnvelopeLayer, p0: Sequence[float], p1: Sequence[float], grow_m: float, top_m: float
) -> bool:
    """True when the straight 3D segment enters no envelope grown by `grow_m` (tops by
    `top_m`)."""
    return layer.first_segment_conflict(p0, p1, grow_m, top_m) is None


def point_free(layer: EnvelopeLayer, p: Sequence[float], grow_m: float, top_m: float) -> bool:
    return not layer.containing(p, grow_m, top_m)


def shortcut(
    points: Sequence[Point3],
    layer: EnvelopeLayer,
    grow_m: float,
    top_m: float,
    lookahead: int = 200,
) -> list[Point3]:
    """Greedy string pulling: from each kept point jump to the farthest later point (within
    `lookahead`) the straight segment reaches freely. A consecutive pair is always kept, so the
    result is never worse than the input's own clearance. This is the usual post-processing of
    grid and field planners; without it their 20 m zig-zags would not be flyable at R = 10 m."""
    if len(points) <= 2:
        return list(points)
    kept = [points[0]]
    i = 0
    n = len(points)
    while i < n - 1:
        nxt = i + 1
        for j in range(min(n - 1, i + lookahead), i + 1, -1):
            if segment_free(layer, points[i], points[j], grow_m, top_m):
                nxt = j
                break
        kept.append(points[nxt])
        i = nxt
    return kept


def fly_through(points: Sequence[Point3], vehicle: Vehicle, step_m: float) -> FloatArray | None:
    """Samples of our 3D Dubins paths through the waypoints (None if one is impossible): the
    same smoothing as our planner's, so no baseline is judged on a different one."""
    kept = [points[0]]
    for p in points[1:]:
        if math.dist(p, kept[-1]) > 1e-6:
            kept.append(p)
    if len(kept) < 2:
        return None
    flown = flyable_samples(kept, vehicle, step_m)
    return None if flown is None else flown[0]


def samples_clear(layer: EnvelopeLayer, samples: FloatArray, params: PlanningParams) -> bool:
    """The envelope check every baseline applies to its own samples before handing them back."""
    hard = hard_margin(params)
    return layer.first_point_conflict(samples, hard, hard) is None


def judge(
    samples: FloatArray | None, index: ObstacleIndex, vehicle: Vehicle, params: PlanningParams
) -> list[str]:
    """The independent verdict on a path: the verifier's list of broken limits (empty when
    the path is acceptable), or a single reason when there is no path."""
    if samples is None:
        return ["no path"]
    points = np.asarray(samples, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) < 2:
        return [f"malformed samples of shape {points.shape}"]
    report = verify_path(points, index.prisms, vertical_ends=vehicle.vertical_takeoff)
    return violations(report, vehicle, params)


def finish(
    start: Sequence[float],
    goal: Sequence[float],
    cruise: Sequence[Point3],
    layer: EnvelopeLayer,
    vehicle: Vehicle,
    params: PlanningParams,
    grows: Sequence[float],
) -> FloatArray | None:
    """Make a raw cruise-band waypoint path flyable: shortcut it at each margin of `grows` in
    turn, add the climb-out from `start` and the glide to `goal` (never shortcut: that would
    leave the cruise band), fit Dubins paths, and keep the first result whose samples clear the
    envelopes. Larger margins leave the Dubins rounding more room; if none works, None."""
    top = hard_margin(params) + TOP_MARGIN_M
    s = (float(start[0]), float(start[1]), float(start[2]))
    g = (float(goal[0]), float(goal[1]), float(goal[2]))
    for grow in grows:
        pulled = shortcut(cruise, layer, grow, top)
        samples = fly_through([s, *pulled, g], vehicle, params.sample_step_m)
        if samples is not None and samples_clear(layer, samples, params):
            return samples
    return None
