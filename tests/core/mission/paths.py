"""Random flyable paths and cities built around them so that the path keeps the safety
distance by construction (a building too close is left out)."""

from __future__ import annotations

import math

import numpy as np
import shapely
from shapely.geometry import box

from core.model import Building, FloatArray

STEP_M = 1.0


def random_path(
    rng: np.random.Generator, vertical_ends: bool, cruise_m: float = 40.0
) -> FloatArray:
    """Straight pieces and turns of radius >= 12 m, climbing or descending at up to 8.5 deg
    with changes of slope no sharper than a 12 m vertical radius, sampled every metre; with
    `vertical_ends` it starts and ends on the ground with a vertical climb and descent,
    without it in the air."""
    x, y, z = 0.0, 0.0, cruise_m
    heading = float(rng.uniform(-math.pi, math.pi))
    pitch = 0.0
    points = [(x, y, z)]
    for _ in range(int(rng.integers(3, 8))):
        length = float(rng.uniform(20, 150))
        curvature = 0.0 if rng.random() < 0.5 else float(rng.uniform(-1 / 12, 1 / 12))
        target = float(rng.uniform(-0.15, 0.15))
        for _ in range(int(length / STEP_M)):
            if (z > 75.0 and target > 0) or (z < 20.0 and target < 0):
                target = -target
            pitch += float(np.clip(target - pitch, -STEP_M / 12, STEP_M / 12))
            heading += curvature * STEP_M
            x += STEP_M * math.cos(pitch) * math.cos(heading)
            y += STEP_M * math.cos(pitch) * math.sin(heading)
            z += STEP_M * math.sin(pitch)
            points.append((x, y, z))
    path = np.asarray(points)
    if not vertical_ends:
        return path
    up = np.column_stack(
        [np.full(41, path[0, 0]), np.full(41, path[0, 1]), np.linspace(0, path[0, 2], 41)]
    )
    down = np.column_stack(
        [np.full(41, path[-1, 0]), np.full(41, path[-1, 1]), np.linspace(path[-1, 2], 0, 41)]
    )
    return np.vstack([up[:-1], path, down[1:]])


def city_around(
    path: FloatArray, rng: np.random.Generator, count: int, clearance_m: float
) -> list[Building]:
    """Up to `count` random boxes near the path, each kept only when every sample of the path
    is at least `clearance_m` from its prism."""
    low = path[:, :2].min(axis=0) - 40
    high = path[:, :2].max(axis=0) + 40
    samples = shapely.points(path[:, :2])
    buildings = []
    for k in range(count):
        cx, cy = rng.uniform(low, high)
        w, d = rng.uniform(8, 40, 2)
        footprint = box(cx - w / 2, cy - d / 2, cx + w / 2, cy + d / 2)
        height = float(rng.uniform(10, 90))
        dh = shapely.distance(samples, footprint)
        dv = np.maximum(path[:, 2] - height, 0.0)
        if float(np.hypot(dh, dv).min()) >= clearance_m:
            buildings.append(Building(footprint, height, f"b{k}"))
    return buildings
