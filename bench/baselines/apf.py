"""APF: an artificial potential field planner, smoothed into a flyable path.

The classic field: a constant-magnitude pull towards the goal and, from every envelope within an
influence distance whose top (plus margin) is above the aircraft, Khatib's repulsion
k (1/d - 1/d0) / d^2 along the outward normal of the grown ellipse. The aircraft steps along the
resulting force at cruise altitude. Fields have local minima (a wall of buildings across the
goal direction); when progress stalls the planner climbs one level (10 m) if the ceiling allows,
which is how a 3D field escapes, otherwise it takes a random sideways step. The trace is then
string-pulled and made flyable (`bench.baselines.common.finish`).

Distances to an ellipse are approximated by (sqrt(u^2 + v^2) - 1) * b in its unit frame, a lower
bound that is exact on the minor axis: good enough to shape a field; safety is checked
separately on the finished samples.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np

from bench.baselines.common import Point3, air_ends, finish, search_checker
from core.airspace.checker import hard_margin_m
from core.airspace.ellipse import unit_frame
from core.airspace.obstacles import ObstacleIndex
from core.model import FloatArray, PlanningParams, Vehicle

STEP_M = 4.0
INFLUENCE_M = 40.0
REPULSION = 4000.0
STALL_WINDOW = 60
"""Steps over which at least `STALL_PROGRESS_M` of progress towards the goal is expected."""
STALL_PROGRESS_M = 20.0
CLIMB_M = 10.0
MAX_STEPS = 20_000
MARGIN_FACTOR = 0.8


def apf(
    start: Sequence[float],
    goal: Sequence[float],
    index: ObstacleIndex,
    vehicle: Vehicle,
    params: PlanningParams,
    budget_s: float,
) -> FloatArray | None:
    """Follow the field from the climb-out point to the glide point; smooth the trace."""
    deadline = time.perf_counter() + budget_s
    layer = index.layer(params.safety_distance_m)
    hard = hard_margin_m(params.sample_step_m)
    grow = hard + MARGIN_FACTOR * vehicle.min_turn_radius_m
    checker = search_checker(layer, params, grow)
    top = checker.margins.top_m
    a, b = air_ends(start, goal, params.cruise_altitude_m, vehicle, checker)
    rng = np.random.default_rng(0)
    p = np.array(a, dtype=float)
    target = np.array(b[:2], dtype=float)
    trace: list[Point3] = [a]
    distances = [float(np.linalg.norm(target - p[:2]))]
    ga, gb = layer.a + grow, layer.b + grow
    for step in range(MAX_STEPS):
        if step % 64 == 0 and time.perf_counter() > deadline:
            return None
        to_goal = target - p[:2]
        remaining = float(np.linalg.norm(to_goal))
        if remaining <= STEP_M:
            trace.append(b)
            break
        force = to_goal / remaining
        dx, dy = p[0] - layer.cx, p[1] - layer.cy
        u, v = unit_frame(dx, dy, layer.cos, layer.sin, ga, gb)
        q = np.sqrt(u * u + v * v)
        d = np.maximum((q - 1.0) * gb, 0.5)
        near = (d < INFLUENCE_M) & (layer.top + top > p[2])
        if near.any():
            nu, nv = u[near] / ga[near], v[near] / gb[near]
            c, s = layer.cos[near], layer.sin[near]
            normal = np.stack((nu * c - nv * s, nu * s + nv * c), axis=1)
            normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-12)
            dn = d[near]
            magnitude = REPULSION * (1.0 / dn - 1.0 / INFLUENCE_M) / (dn * dn)
            force = force + (magnitude[:, None] * normal).sum(axis=0)
        norm = float(np.linalg.norm(force))
        direction = force / norm if norm > 1e-9 else rng.normal(size=2)
        candidate = p.copy()
        candidate[:2] += STEP_M * direction / max(np.linalg.norm(direction), 1e-12)
        if not checker.point_clear(candidate):
            candidate = p.copy()  # pushed into an envelope: treat as a stall
        stalled = (
            len(distances) > STALL_WINDOW
            and distances[-STALL_WINDOW] - remaining < STALL_PROGRESS_M
        )
        if stalled or np.array_equal(candidate, p):
            if p[2] + CLIMB_M <= params.max_altitude_m:
                candidate = p.copy()
                candidate[2] += CLIMB_M
            else:
                side = np.array([-to_goal[1], to_goal[0]]) / remaining
                candidate = p.copy()
                candidate[:2] += STEP_M * side * rng.choice((-1.0, 1.0))
            if not checker.point_clear(candidate):
                continue
            distances = distances[-1:]  # a fresh window after an escape
        p = candidate
        trace.append((float(p[0]), float(p[1]), float(p[2])))
        distances.append(float(np.linalg.norm(target - p[:2])))
    else:
        return None
    if trace[-1] != b:
        return None
    # A trace that climbed reaches the (cruise-altitude) glide point on a descent, which the
    # string pulling spreads out and the Dubins fit keeps within the pitch limit.
    return finish(
        start, goal, trace, layer, vehicle, params, (hard + 0.3 * vehicle.min_turn_radius_m, grow)
    )
