"""Invariants of the leg planner over random scenes of the paper's five environments.

Every scene has an open way round (the map is not walled in), so every leg must be planned;
every leg must pass the independent verifier against the real prisms: clearance >= r,
curvature <= 1/R both ways, pitch within the limits, altitude within [0, H_max]."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bench.scenarios import Environment, generate_environment
from core.airspace.obstacles import ObstacleIndex
from core.leg.planner import plan_leg
from core.model import LegFailure, LegResult, PlanningParams, Strategy, Vehicle
from core.verify import verify_path, violations

SCENES = settings(
    max_examples=200, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)

# Obstacle counts per environment at 1 km and 2 km, as in Table 3 (E1-E15).
COUNTS = {
    Environment.SPARSE_CORRIDORS: (8, 32),
    Environment.SPARSE_CYLINDERS: (8, 32),
    Environment.DENSE_CORRIDORS: (20, 80),
    Environment.DENSE_CYLINDERS: (40, 160),
    Environment.DENSE_CYLINDERS_CORRIDORS: (30, 120),
}


@st.composite
def scenes(draw: st.DrawFn) -> tuple:
    environment = draw(st.sampled_from(list(Environment)))
    large = draw(st.booleans())
    low, high = COUNTS[environment]
    n = draw(st.integers(max(1, low // 2), high if large else low))
    scenario = generate_environment(
        environment, n, 2000.0 if large else 1000.0, draw(st.integers(0, 2**31 - 1))
    )
    vehicle = Vehicle(
        vertical_takeoff=draw(st.booleans()),
        min_turn_radius_m=draw(st.sampled_from([5.0, 10.0, 20.0])),
    )
    params = PlanningParams(
        safety_distance_m=draw(st.sampled_from([2.0, 5.0, 10.0])),
        sample_step_m=draw(st.sampled_from([0.5, 1.0, 2.0])),
        allow_fly_over=draw(st.booleans()),
        time_budget_s=10.0,
    )
    strategy = draw(st.sampled_from(list(Strategy)))
    return scenario, vehicle, params, strategy


@SCENES
@given(scenes())
def test_every_leg_is_planned_and_verified(scene: tuple) -> None:
    scenario, vehicle, params, strategy = scene
    index = ObstacleIndex(scenario.buildings)
    result = plan_leg(scenario.start, scenario.goal, index, vehicle, params, 1.0, strategy=strategy)
    assert isinstance(result, LegResult), (
        (result.reason, result.message) if isinstance(result, LegFailure) else result
    )
    report = verify_path(result.samples, index.prisms, vertical_ends=vehicle.vertical_takeoff)
    assert violations(report, vehicle, params) == []
    assert report.min_clearance_m >= params.safety_distance_m
    np.testing.assert_allclose(result.samples[0], scenario.start, atol=1e-9)
    np.testing.assert_allclose(result.samples[-1], scenario.goal, atol=1e-9)
    steps = np.linalg.norm(np.diff(result.samples, axis=0), axis=1)
    assert steps.max() <= params.sample_step_m + 1e-9
    assert result.length_m >= float(np.linalg.norm(np.subtract(scenario.goal, scenario.start)))
