"""Bounded work per leg (issue 10, item 1): a path longer than the leg may be is refused before
it is sampled (`path_too_long`, with both figures), and the planning deadline is checked inside
sampling and verification, not only between steps."""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
import pytest
from shapely.geometry import box

import core.leg.flyable as flyable
from core import (
    MAX_LEG_SAMPLES,
    Building,
    Configuration,
    FailureReason,
    LegFailure,
    LegResult,
    ObstacleIndex,
    PlanningParams,
    PlanningTimeoutError,
    Vehicle,
    plan_leg,
    verify_path,
)
from core.dubins import SAMPLE_BLOCK, dubins_path_3d
from core.leg.flyable import flyable_samples
from core.leg.limits import max_length_m, reference_length_m

WALL = ObstacleIndex([Building(box(-1000, 10, 1000, 20), 200.0, "wall")])
"""A 2 km wall above the ceiling: from one side of it to the other, 40 m apart, is 2 km."""
SHED = ObstacleIndex([Building(box(0, 3000, 10, 3010), 10.0, "shed")])
FIXED_WING = Vehicle(vertical_takeoff=False)


def _expired() -> float:
    return time.monotonic() - 1.0


def test_a_detour_far_longer_than_the_leg_is_path_too_long_with_both_figures() -> None:
    params = PlanningParams(time_budget_s=10.0)
    result = plan_leg((0, 0, 0), (0, 40, 0), WALL, Vehicle(), params)
    assert isinstance(result, LegFailure)
    assert result.reason is FailureReason.PATH_TOO_LONG
    assert result.length_m is not None and result.max_length_m is not None
    assert result.length_m > result.max_length_m
    assert result.max_length_m == pytest.approx(
        max_length_m((0, 0, 0), (0, 40, 0), Vehicle(), params)
    )
    assert f"{result.length_m:.0f} m" in result.message


def test_a_path_within_the_stretch_is_planned() -> None:
    """The same wall, with the goal along it: the detour is within the stretch."""
    params = PlanningParams(time_budget_s=10.0)
    result = plan_leg((0, 0, 0), (-1100, 40, 0), WALL, Vehicle(), params)
    assert isinstance(result, LegResult), result
    assert result.length_m <= max_length_m((0, 0, 0), (-1100, 40, 0), Vehicle(), params)


@pytest.mark.parametrize("vehicle", [Vehicle(), FIXED_WING], ids=["vtol", "fixed_wing"])
def test_more_samples_than_one_leg_may_have_is_path_too_long(vehicle: Vehicle) -> None:
    """25 km at a 0.1 m step is 250,000 samples: refused before any is made."""
    fine = PlanningParams(time_budget_s=10.0, sample_step_m=0.1)
    result = plan_leg((0, 0, 0), (25_000, 0, 0), SHED, vehicle, fine)
    assert isinstance(result, LegFailure) and result.reason is FailureReason.PATH_TOO_LONG
    assert result.max_length_m == pytest.approx(MAX_LEG_SAMPLES * 0.1)
    coarse = PlanningParams(time_budget_s=10.0, sample_step_m=1.0)
    planned = plan_leg((0, 0, 0), (25_000, 0, 0), SHED, vehicle, coarse)
    assert isinstance(planned, LegResult), planned
    assert len(planned.samples) <= MAX_LEG_SAMPLES


def test_the_reference_length_counts_the_climb_at_the_pitch_limit() -> None:
    """A fixed-wing hop of 100 m to a 500 m cruise climbs 14 km at 2 degrees each way: the
    stretch is measured against that, not against the 100 m."""
    shallow = Vehicle(vertical_takeoff=False, max_climb_deg=2.0, max_descent_deg=2.0)
    reference = reference_length_m((0, 0, 0), (100, 0, 0), shallow, 500.0)
    assert reference == pytest.approx(100 + 2 * 500 / math.sin(math.radians(2.0)))
    assert reference_length_m((0, 0, 0), (100, 0, 0), Vehicle(), 60.0) == pytest.approx(220.0)


def _long_helix() -> Any:
    """A 3D Dubins path climbing 400 m at 2 degrees: some 11 km of helix."""
    start = Configuration(0.0, 0.0, 0.0, 0.0, 0.0)
    goal = Configuration(50.0, 0.0, 400.0, 0.0, 0.0)
    path = dubins_path_3d(start, goal, 10.0, 10.0, math.radians(2.0), math.radians(2.0))
    assert path is not None and path.loops > 0
    return path


def test_an_expired_deadline_stops_dubins_sampling() -> None:
    path = _long_helix()
    with pytest.raises(PlanningTimeoutError):
        path.sample(1.0, deadline=_expired())
    assert len(path.sample(1.0)) == math.floor(path.length_m) + 2


def test_sampling_checks_the_deadline_between_blocks(monkeypatch: pytest.MonkeyPatch) -> None:
    """A clock that runs out after the first block stops a long path mid-way."""
    import core.dubins as dubins

    path = _long_helix()
    assert path.length_m / 0.25 > 2 * SAMPLE_BLOCK
    checks: list[str] = []

    def counting(deadline: float, doing: str) -> None:
        assert math.isinf(deadline)
        checks.append(doing)
        if len(checks) > 2:
            raise PlanningTimeoutError(doing)

    monkeypatch.setattr(dubins, "check_deadline", counting)
    with pytest.raises(PlanningTimeoutError):
        path.sample(0.25, deadline=math.inf)
    assert len(checks) == 3


def test_an_expired_deadline_stops_flyable_sampling() -> None:
    points = [(0.0, 0.0, 0.0), (0.0, 0.0, 60.0), (300.0, 0.0, 60.0), (300.0, 0.0, 0.0)]
    with pytest.raises(PlanningTimeoutError):
        flyable_samples(points, FIXED_WING, 1.0, deadline=_expired())


def test_an_expired_deadline_stops_verification() -> None:
    samples = np.column_stack([np.linspace(-50, 50, 400), np.zeros(400), np.full(400, 30.0)])
    index = ObstacleIndex([Building(box(-5, 20, 5, 30), 40.0, "b")])
    verify_path(samples, index.prisms, vertical_ends=False)
    with pytest.raises(PlanningTimeoutError):
        verify_path(samples, index.prisms, vertical_ends=False, deadline=_expired())


def test_a_budget_running_out_inside_verification_is_budget_exhausted(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The planner's own deadline reaches the verifier: a clock that jumps past it there
    makes the leg a typed timeout, never an exception or a partial path."""
    real = flyable.verify_path
    reached: list[float] = []

    def late(*args: Any, deadline: float, **kwargs: Any) -> Any:
        reached.append(deadline)
        return real(*args, deadline=time.monotonic() - 1.0, **kwargs)

    monkeypatch.setattr(flyable, "verify_path", late)
    index = ObstacleIndex([Building(box(100, -20, 140, 20), 40.0, "b0")])
    params = PlanningParams(time_budget_s=10.0)
    result = plan_leg((0, 0, 0), (3000, 0, 0), index, FIXED_WING, params)
    assert isinstance(result, LegFailure) and result.reason is FailureReason.BUDGET_EXHAUSTED
    assert reached and all(math.isfinite(d) for d in reached)


def test_a_tiny_budget_on_a_long_fixed_wing_leg_is_budget_exhausted() -> None:
    """The longest legal kind of leg (2-degree climbs to 500 m, 44 km of path) with a budget
    gone before it starts: a typed timeout, never a path or an exception."""
    shallow = Vehicle(vertical_takeoff=False, max_climb_deg=2.0, max_descent_deg=2.0)
    params = PlanningParams(
        cruise_altitude_m=500.0, max_altitude_m=500.0, sample_step_m=1.0, time_budget_s=1e-6
    )
    result = plan_leg((0, 0, 0), (15_000, 0, 0), SHED, shallow, params)
    assert isinstance(result, LegFailure) and result.reason is FailureReason.BUDGET_EXHAUSTED


def test_an_expired_deadline_stops_the_check_of_flown_samples() -> None:
    """The envelope check of a long flyable path goes block by block, deadline first; the
    blocks overlap by a sample, so it judges exactly what one call would."""
    from core.airspace.checker import AirspaceChecker, Margins
    from core.leg.attempts import CLEAR_BLOCK, _clear

    layer = WALL.layer(5.0)
    checker = AirspaceChecker(layer, Margins(3.0, 1.0, 2.0), 90.0)
    across = np.column_stack(
        [
            np.zeros(3 * CLEAR_BLOCK),
            np.linspace(-100, 100, 3 * CLEAR_BLOCK),
            np.full(3 * CLEAR_BLOCK, 50.0),
        ]
    )
    beside = across + np.array([1500.0, 0.0, 0.0])
    for samples in (across, beside):
        assert _clear(checker, samples, math.inf) == checker.samples_clear(samples)
    with pytest.raises(PlanningTimeoutError):
        _clear(checker, beside, _expired())


def test_verification_window_by_window_measures_what_one_pass_does() -> None:
    from core.verify import SEARCH_RADIUS_M, SPACING_M, _least_clearance

    rng = np.random.default_rng(5)
    index = ObstacleIndex(
        [
            Building(box(x, y, x + 20, y + 20), 30.0, f"b{k}")
            for k, (x, y) in enumerate(rng.uniform(-900, 900, (30, 2)))
        ]
    )
    t = np.linspace(0.0, 1.0, 20_000)
    samples = np.column_stack([1800 * t - 900, 300 * np.sin(9 * t), 20 + 15 * np.cos(5 * t)])
    report = verify_path(samples, index.prisms, vertical_ends=False)
    whole = _least_clearance(samples, index.prisms, SEARCH_RADIUS_M, SPACING_M, math.inf)
    assert (report.min_clearance_m, report.nearest_building_id) == whole
