"""What every baseline shares: the planner interface, the way a waypoint polyline is made
flyable, and the checks a path must pass before it may be counted.

The comparison is only fair if every planner is judged by the same rules, so nothing here
trusts a planner: a baseline hands back samples, and `judge` runs the project's independent
verifier on them (clearance to the real prisms, curvature, pitch, ceiling). A planner that cannot
produce a path returns None; a path that fails `judge` is a failure too.

Airspace rule shared by the baselines: between take-off and landing they fly in the band from
the cruise altitude to the ceiling, as 3DE-PP does (the paper's "constraints of cruise
altitude"). Without it a baseline could undercut every envelope-based planner by flying low
among the buildings, which is not the problem the paper poses. Whether a point or a segment is
clear they ask the planner's own airspace checker (`core.airspace.checker`): their search keeps
its margin everywhere (`search_checker`), their flown samples the hard margin
(`flight_checker`), as ours do.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from core.airspace.checker import OVER_TOP_M, AirspaceChecker, Margins, hard_margin_m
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

PULL_LOOKAHEAD = 200
"""How many points ahead the string pulling of a baseline's path looks."""

CLIMB_FRACTION = 0.9
"""Baselines climb out and glide in on straight slopes at this share of the pitch limit: the
vertical Dubins arcs at either end of a slope need a little room below the limit."""


def search_checker(layer: EnvelopeLayer, params: PlanningParams, grow_m: float) -> AirspaceChecker:
    """What a baseline's search keeps: `grow_m` from every envelope, its waypoints too (no
    relaxation near a segment's ends: the hard margin is `grow_m` as well), the hard margin
    plus `OVER_TOP_M` over the tops."""
    hard = hard_margin_m(params.sample_step_m)
    return AirspaceChecker(layer, Margins(grow_m, grow_m, hard + OVER_TOP_M), params.max_altitude_m)


def flight_checker(layer: EnvelopeLayer, params: PlanningParams) -> AirspaceChecker:
    """What a baseline's flown samples keep: the hard margin, as ours."""
    hard = hard_margin_m(params.sample_step_m)
    return AirspaceChecker(layer, Margins(hard, hard, hard + OVER_TOP_M), params.max_altitude_m)


def climb_slope(vehicle: Vehicle) -> float:
    """Height gained per horizontal metre on a baseline's climb-out (and lost on its glide)."""
    return math.tan(CLIMB_FRACTION * min(vehicle.max_climb_rad, vehicle.max_descent_rad))


def air_ends(
    start: Sequence[float],
    goal: Sequence[float],
    altitude_m: float,
    vehicle: Vehicle,
    checker: AirspaceChecker | None = None,
) -> tuple[Point3, Point3]:
    """Where a straight climb from `start` towards `goal` reaches `altitude_m`, and where the
    straight glide to `goal` must begin. Baselines plan between these two points. When a
    `checker` is given and it finds a slope not clear, that end climbs (or descends) in a helix
    over its own point instead, as a fixed-wing aircraft with no room would; the Dubins fit
    then turns the vertical step into loops."""
    sx, sy, sz = (float(v) for v in start[:3])
    gx, gy, gz = (float(v) for v in goal[:3])
    d = math.hypot(gx - sx, gy - sy)
    ux, uy = ((gx - sx) / d, (gy - sy) / d) if d > 1e-9 else (1.0, 0.0)
    slope = climb_slope(vehicle)
    run_up = max(altitude_m - sz, 0.0) / slope
    run_down = max(altitude_m - gz, 0.0) / slope
    a = (sx + ux * run_up, sy + uy * run_up, altitude_m)
    b = (gx - ux * run_down, gy - uy * run_down, altitude_m)
    if checker is not None:
        if not (checker.point_clear(a) and checker.segment_clear((sx, sy, sz), a)):
            a = (sx, sy, altitude_m)
        if not (checker.point_clear(b) and checker.segment_clear(b, (gx, gy, gz))):
            b = (gx, gy, altitude_m)
    return a, b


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
    """Make a raw cruise-band waypoint path flyable: pull it taut (greedy string pulling,
    looking `PULL_LOOKAHEAD` points ahead) at each margin of `grows` in turn, add the climb-out
    from `start` and the glide to `goal` (never pulled: that would leave the cruise band), fit
    Dubins paths, and keep the first result whose samples clear the envelopes. Larger margins
    leave the Dubins rounding more room; if none works, None. Without the pulling, the 20 m
    zig-zags of grid and field planners would not be flyable at R = 10 m."""
    s = (float(start[0]), float(start[1]), float(start[2]))
    g = (float(goal[0]), float(goal[1]), float(goal[2]))
    flight = flight_checker(layer, params)
    for grow in grows:
        pulled = search_checker(layer, params, grow).pull_taut(cruise, lookahead=PULL_LOOKAHEAD)
        samples = fly_through([s, *pulled, g], vehicle, params.sample_step_m)
        if samples is not None and flight.samples_clear(samples):
            return samples
    return None
