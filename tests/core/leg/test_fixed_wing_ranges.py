"""Fixed-wing vehicles anywhere in their documented ranges: the planner returns a path that
verifies (under the ceiling included) or a typed failure, never a path its own verifier
rejects.

A vertical radius of 500 m and a 60-degree climb turn the pitch so slowly that the vertical arc
out of a steep helix alone rose 240 m: the planner used to return a path 158 m above a 90 m
ceiling, which `finish` refused with `UnsafePathError` (a 500 for the client)."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from shapely.geometry import box

from core import (
    PLANNING_BOUNDS,
    VEHICLE_BOUNDS,
    Building,
    LegFailure,
    LegResult,
    ObstacleIndex,
    PlanningParams,
    Vehicle,
    plan_leg,
    verify_path,
    violations,
)
from tests.support.scenes import Scene, scenes

BLOCK = ObstacleIndex([Building(box(100, -20, 140, 20), 40.0, "b0")])


def _in_range(name: str) -> st.SearchStrategy[float]:
    """Anywhere in the field's documented range, its ends often."""
    bounds = VEHICLE_BOUNDS[name]
    return st.one_of(
        st.sampled_from([bounds.minimum, bounds.maximum]),
        st.floats(bounds.minimum, bounds.maximum, allow_nan=False),
    )


def _assert_flyable(result: LegResult, vehicle: Vehicle, params: PlanningParams) -> None:
    report = verify_path(result.samples, BLOCK.prisms, vertical_ends=False)
    assert violations(report, vehicle, params) == []
    assert result.samples[:, 2].max() <= params.max_altitude_m + 1e-6
    assert result.report.max_altitude_m <= params.max_altitude_m + 1e-6


@pytest.mark.parametrize(
    ("vertical_radius_m", "climb_deg", "goal_x"),
    [(500.0, 60.0, 400.0), (200.0, 60.0, 400.0), (500.0, 30.0, 400.0), (500.0, 60.0, 1500.0)],
)
def test_a_slow_pull_up_stays_under_the_ceiling(
    vertical_radius_m: float, climb_deg: float, goal_x: float
) -> None:
    vehicle = Vehicle(
        vertical_takeoff=False,
        min_vertical_radius_m=vertical_radius_m,
        max_climb_deg=climb_deg,
        max_descent_deg=climb_deg,
    )
    params = PlanningParams(time_budget_s=10.0)
    result = plan_leg((0.0, 0.0, 0.0), (goal_x, 0.0, 0.0), BLOCK, vehicle, params)
    assert isinstance(result, LegResult), result
    _assert_flyable(result, vehicle, params)


@st.composite
def fixed_wings(draw: st.DrawFn) -> Vehicle:
    return Vehicle(
        vertical_takeoff=False,
        min_turn_radius_m=draw(st.sampled_from([5.0, 10.0, 30.0, 100.0])),
        min_vertical_radius_m=draw(_in_range("min_vertical_radius_m")),
        max_climb_deg=draw(_in_range("max_climb_deg")),
        max_descent_deg=draw(_in_range("max_descent_deg")),
        cruise_speed_mps=draw(_in_range("cruise_speed_mps")),
    )


@st.composite
def ceilings(draw: st.DrawFn) -> PlanningParams:
    low = PLANNING_BOUNDS["cruise_altitude_m"].minimum
    cruise = draw(st.floats(low, 150.0))
    ceiling = draw(st.floats(cruise, PLANNING_BOUNDS["max_altitude_m"].maximum))
    return PlanningParams(
        cruise_altitude_m=cruise, max_altitude_m=ceiling, sample_step_m=2.0, time_budget_s=2.0
    )


@st.composite
def hops(draw: st.DrawFn) -> Scene:
    """A leg past one low block, short (a helix at both ends) to long."""
    x = draw(st.floats(30.0, 1500.0))
    y = draw(st.floats(-300.0, 300.0))
    return Scene((), BLOCK, (0.0, -100.0, 0.0), (x, y, 0.0))


@settings(
    max_examples=60,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
@given(st.one_of(hops(), scenes(max_buildings=4)), fixed_wings(), ceilings())
def test_every_fixed_wing_path_verifies_under_the_ceiling(
    scene: Scene, vehicle: Vehicle, params: PlanningParams
) -> None:
    result = plan_leg(scene.start, scene.goal, scene.index, vehicle, params)
    if isinstance(result, LegFailure):
        return
    report = verify_path(result.samples, scene.index.prisms, vertical_ends=False)
    assert violations(report, vehicle, params) == []
    assert result.samples[:, 2].max() <= params.max_altitude_m + 1e-6
    assert result.samples[:, 2].min() >= -1e-6
