"""Legs between random street-level points in Tokyo's Marunouchi (real PLATEAU buildings):
r = 5 m, ceiling 150 m, every leg planned and verified against the real prisms."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from core.airspace.obstacles import ObstacleIndex
from core.leg.planner import plan_leg
from core.model import LegResult, PlanningParams, Vehicle
from core.verify import verify_path, violations
from tests.support.cities import load_buildings

PARAMS = PlanningParams(
    cruise_altitude_m=60.0, max_altitude_m=150.0, safety_distance_m=5.0, time_budget_s=10.0
)


@pytest.fixture(scope="module")
def marunouchi() -> ObstacleIndex:
    buildings, _ = load_buildings("tokyo-marunouchi-buildings.geojson", "measuredHeight", 30.0)
    return ObstacleIndex(buildings)


def _street_points(index: ObstacleIndex, count: int, seed: int) -> np.ndarray:
    """Ground points at least r + 1 m from every building, in the middle of the extract."""
    footprints = [b.footprint for b in index.buildings]
    tree = shapely.STRtree(footprints)
    x0, y0, x1, y1 = shapely.total_bounds(footprints)
    rng = np.random.default_rng(seed)
    points: list[tuple[float, float]] = []
    while len(points) < count:
        x = rng.uniform(x0 + 300, x1 - 300)
        y = rng.uniform(y0 + 300, y1 - 300)
        near = tree.query(
            shapely.Point(x, y), predicate="dwithin", distance=PARAMS.safety_distance_m + 1.0
        )
        if len(near) == 0:
            points.append((x, y))
    return np.asarray(points)


@pytest.mark.slow
def test_fifty_street_level_legs_in_marunouchi(marunouchi: ObstacleIndex) -> None:
    points = _street_points(marunouchi, 100, seed=7)
    vehicle = Vehicle()
    failures = []
    for k in range(50):
        start = (*points[2 * k], 0.0)
        goal = (*points[2 * k + 1], 0.0)
        result = plan_leg(start, goal, marunouchi, vehicle, PARAMS, 2.0)
        if not isinstance(result, LegResult):
            failures.append((k, result.reason, result.message))
            continue
        report = verify_path(result.samples, marunouchi.prisms, vertical_ends=True)
        assert violations(report, vehicle, PARAMS) == []
        assert report.min_clearance_m >= PARAMS.safety_distance_m
    assert failures == []
