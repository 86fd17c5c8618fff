"""core.mission.thinning: few waypoints whose straight path, corners rounded within the
acceptance radius, still passes the verifier and stays near the planned path."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree
from shapely.geometry import box

from core.mission.thinning import ThinningError, ThinningOptions, thin_leg
from core.model import Building, PlanningParams, Vehicle
from core.verify import PrismSet, verify_path, violations
from tests.core.mission.paths import city_around, random_path

PARAMS = PlanningParams(cruise_altitude_m=40.0, max_altitude_m=120.0, safety_distance_m=5.0)
VTOL = Vehicle()
FIXED_WING = Vehicle(vertical_takeoff=False)
OPTIONS = ThinningOptions(acceptance_radius_m=2.0, max_deviation_m=5.0)


def _column(x: float, y: float, z0: float, z1: float) -> np.ndarray:
    return np.column_stack([np.full(21, x), np.full(21, y), np.linspace(z0, z1, 21)])


def _line(a: tuple[float, float, float], b: tuple[float, float, float]) -> np.ndarray:
    n = math.ceil(math.dist(a, b))
    return np.linspace(a, b, n + 1)


def _around_corner() -> tuple[np.ndarray, list[Building]]:
    """A level leg at 30 m that turns a building's corner at 6 m from it (safety 5 m); the
    building stands at x in [0, 40], y in [0, 40], 60 m tall. Cutting the corner by more than
    a metre enters the safety zone."""
    corner = (46.0, -6.0, 30.0)
    arc = [
        (40.0 + 6.0 * math.cos(t), 6.0 * math.sin(t), 30.0)
        for t in np.linspace(-math.pi / 2, 0.0, 12)
    ]
    del corner
    path = np.vstack(
        [
            _column(0.0, -6.0, 0.0, 30.0),
            _line((0.0, -6.0, 30.0), arc[0])[1:],
            np.asarray(arc[1:]),
            _line(arc[-1], (46.0, 40.0, 30.0))[1:],
            _column(46.0, 40.0, 30.0, 0.0)[1:],
        ]
    )
    return path, [Building(box(0, 0, 40, 40), 60.0, "tower")]


def _plain_douglas_peucker(points: np.ndarray, tolerance_m: float) -> list[int]:
    """Textbook 3D Douglas-Peucker, blind to buildings: what the thinner must not be."""

    def distance(index: int, lo: int, hi: int) -> float:
        a, b, p = points[lo], points[hi], points[index]
        ab = b - a
        t = float(np.clip((p - a) @ ab / (ab @ ab), 0, 1))
        return float(np.linalg.norm(p - (a + t * ab)))

    keep = {0, len(points) - 1}
    stack = [(0, len(points) - 1)]
    while stack:
        lo, hi = stack.pop()
        if hi - lo < 2:
            continue
        far = max(range(lo + 1, hi), key=lambda k: distance(k, lo, hi))
        if distance(far, lo, hi) > tolerance_m:
            keep.add(far)
            stack.extend(((lo, far), (far, hi)))
    return sorted(keep)


def test_a_straight_leg_needs_only_its_ends_and_the_tops_of_its_columns() -> None:
    path = np.vstack(
        [
            _column(0, 0, 0, 40),
            _line((0, 0, 40), (600, 0, 40))[1:],
            _column(600, 0, 40, 0)[1:],
        ]
    )
    thinned = thin_leg(path, PrismSet([]), VTOL, PARAMS, OPTIONS)
    assert thinned.indices == (0, 20, len(path) - 21, len(path) - 1)
    np.testing.assert_allclose(thinned.waypoints[1], [0, 0, 40])
    assert thinned.corner_cut_m == (0.0, 2.0, 2.0, 0.0)
    assert thinned.max_deviation_m <= OPTIONS.max_deviation_m


def test_blind_douglas_peucker_cuts_into_the_safety_zone_where_the_thinner_keeps_points() -> None:
    path, buildings = _around_corner()
    prisms = PrismSet(buildings)
    assert verify_path(path, prisms, vertical_ends=True).min_clearance_m >= 5.0
    blind = path[_plain_douglas_peucker(path, OPTIONS.max_deviation_m)]
    assert verify_path(blind, prisms, vertical_ends=True).min_clearance_m < 5.0

    thinned = thin_leg(path, prisms, VTOL, PARAMS, OPTIONS)
    report = verify_path(thinned.waypoints, prisms, vertical_ends=True)
    assert report.min_clearance_m >= 5.0
    assert thinned.min_clearance_m >= 5.0
    assert len(thinned.indices) > len(blind)


def test_a_corner_whose_rounding_would_touch_the_zone_gets_more_waypoints() -> None:
    path, buildings = _around_corner()
    prisms = PrismSet(buildings)
    small = thin_leg(path, prisms, VTOL, PARAMS, ThinningOptions(acceptance_radius_m=0.1))
    large = thin_leg(path, prisms, VTOL, PARAMS, ThinningOptions(acceptance_radius_m=5.0))
    assert len(large.indices) >= len(small.indices)
    assert large.min_clearance_m >= 5.0


def test_the_acceptance_radius_may_not_exceed_the_safety_distance() -> None:
    path, buildings = _around_corner()
    with pytest.raises(ValueError, match="acceptance_radius_m"):
        thin_leg(path, PrismSet(buildings), VTOL, PARAMS, ThinningOptions(acceptance_radius_m=6))


def test_a_path_that_does_not_keep_the_distance_is_refused() -> None:
    path = np.vstack([_column(0, 0, 0, 30), _line((0, 0, 30), (100, 0, 30))[1:]])
    touching = [Building(box(40, 1, 60, 20), 50.0, "close")]
    with pytest.raises(ThinningError):
        thin_leg(path, PrismSet(touching), VTOL, PARAMS, OPTIONS)


def test_fixed_wing_corners_fit_the_turning_radius_in_the_acceptance_radius() -> None:
    rng = np.random.default_rng(3)
    path = random_path(rng, vertical_ends=False)
    thinned = thin_leg(path, PrismSet([]), FIXED_WING, PARAMS, OPTIONS)
    w = thinned.waypoints
    assert len(w) > 2
    for k in range(1, len(w) - 1):
        u, v = w[k] - w[k - 1], w[k + 1] - w[k]
        turn = abs(
            (math.atan2(v[1], v[0]) - math.atan2(u[1], u[0]) + math.pi) % (2 * math.pi) - math.pi
        )
        climb_change = abs(
            math.atan2(v[2], math.hypot(v[0], v[1])) - math.atan2(u[2], math.hypot(u[0], u[1]))
        )
        cut = thinned.corner_cut_m[k]
        assert cut >= FIXED_WING.min_turn_radius_m * math.tan(turn / 2) - 1e-9
        assert cut >= FIXED_WING.min_vertical_radius_m * math.tan(climb_change / 2) - 1e-9


def _deviation_bound(path: np.ndarray, waypoints: np.ndarray) -> float:
    """Distance both ways between the polyline through `waypoints` and the planned samples,
    measured here on points 0.1 m apart, nearest neighbours (within 0.05 m of the truth)."""

    def dense(points: np.ndarray) -> np.ndarray:
        parts = [
            np.linspace(points[k], points[k + 1], max(2, math.ceil(np.linalg.norm(d) / 0.1) + 1))
            for k, d in enumerate(np.diff(points, axis=0))
        ]
        return np.vstack(parts)

    planned, flown = dense(path), dense(waypoints)
    outward, _ = cKDTree(planned).query(flown)
    inward, _ = cKDTree(flown).query(planned)
    return float(max(outward.max(), inward.max()))


@settings(max_examples=25)
@given(
    seed=st.integers(0, 2**31 - 1),
    vertical=st.booleans(),
    acceptance=st.sampled_from([0.5, 2.0, 5.0]),
    deviation=st.sampled_from([1.0, 5.0, 15.0]),
)
def test_thinned_paths_pass_the_verifier_and_stay_near_the_plan(
    seed: int, vertical: bool, acceptance: float, deviation: float
) -> None:
    rng = np.random.default_rng(seed)
    path = random_path(rng, vertical_ends=vertical)
    buildings = city_around(path, rng, count=40, clearance_m=5.3)
    prisms = PrismSet(buildings)
    vehicle = VTOL if vertical else FIXED_WING
    options = ThinningOptions(acceptance_radius_m=acceptance, max_deviation_m=deviation)
    thinned = thin_leg(path, prisms, vehicle, PARAMS, options)

    assert thinned.indices[0] == 0 and thinned.indices[-1] == len(path) - 1
    assert list(thinned.indices) == sorted(set(thinned.indices))
    np.testing.assert_array_equal(thinned.waypoints, path[list(thinned.indices)])
    report = verify_path(thinned.waypoints, prisms, vertical_ends=vertical)
    assert violations(report, vehicle, PARAMS, curvature_tolerance=math.inf) == []
    # The corners rounded within their cut distance clear the buildings too.
    w, cuts = thinned.waypoints, thinned.corner_cut_m
    for k in range(1, len(w) - 1):
        u = (w[k] - w[k - 1]) / np.linalg.norm(w[k] - w[k - 1])
        v = (w[k + 1] - w[k]) / np.linalg.norm(w[k + 1] - w[k])
        chord = np.stack((w[k] - cuts[k] * u, w[k] + cuts[k] * v))
        assert verify_path(chord, prisms, vertical_ends=False).min_clearance_m >= 5.0
        assert cuts[k] <= acceptance
    measured = _deviation_bound(path, thinned.waypoints)
    assert measured <= thinned.max_deviation_m + 0.06
    assert thinned.max_deviation_m <= deviation
    if vertical:
        assert len(thinned.indices) >= 4
        assert thinned.waypoints[1][2] == pytest.approx(path[40][2])
