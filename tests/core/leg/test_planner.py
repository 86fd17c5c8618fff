"""The leg planner on small named cities whose right answer is known, and the contract of its
result: verified, sampled finely, energy from the one formula, typed failures."""

from __future__ import annotations

import math

import numpy as np
import pytest
from shapely.geometry import Point, Polygon, box

from core.airspace.obstacles import ObstacleIndex
from core.energy import path_energy_wh
from core.leg.planner import plan_leg
from core.model import (
    Building,
    FailureReason,
    LegFailure,
    LegResult,
    PlanningParams,
    Strategy,
    Vehicle,
)
from core.verify import verify_path, violations

PARAMS = PlanningParams(
    cruise_altitude_m=60.0, max_altitude_m=90.0, safety_distance_m=5.0, time_budget_s=5.0
)
VTOL = Vehicle(vertical_takeoff=True)
FIXED_WING = Vehicle(vertical_takeoff=False)


def _plan(
    buildings: list[Building],
    start: tuple,
    goal: tuple,
    vehicle: Vehicle = VTOL,
    params: PlanningParams = PARAMS,
    **kw: object,
) -> LegResult | LegFailure:
    return plan_leg(start, goal, ObstacleIndex(buildings), vehicle, params, 0.0, **kw)


def _assert_verified(
    result: LegResult | LegFailure,
    buildings: list[Building],
    vehicle: Vehicle,
    params: PlanningParams = PARAMS,
) -> LegResult:
    assert isinstance(result, LegResult), result
    report = verify_path(
        result.samples, ObstacleIndex(buildings).prisms, vertical_ends=vehicle.vertical_takeoff
    )
    assert violations(report, vehicle, params) == []
    assert report.min_clearance_m >= params.safety_distance_m
    steps = np.linalg.norm(np.diff(result.samples, axis=0), axis=1)
    assert steps.max() <= params.sample_step_m + 1e-9
    return result


def test_empty_city_flies_straight_up_across_and_down() -> None:
    result = _assert_verified(_plan([], (0, 0, 0), (500, 0, 0)), [], VTOL)
    assert result.length_m == pytest.approx(500 + 2 * 60, rel=1e-6)
    np.testing.assert_allclose(result.samples[0], [0, 0, 0])
    np.testing.assert_allclose(result.samples[-1], [500, 0, 0])
    assert [d.action for d in result.decisions] == ["direct"]
    assert result.energy_wh == pytest.approx(path_energy_wh(result.samples, VTOL, 0.0))
    assert result.duration_s == pytest.approx(result.length_m / VTOL.cruise_speed_mps)


def test_tower_above_the_ceiling_is_flown_around() -> None:
    tower = Building(box(200, -30, 260, 30), 150.0, "tower")
    result = _assert_verified(_plan([tower], (0, 0, 0), (500, 0, 0)), [tower], VTOL)
    assert [d.action for d in result.decisions] == ["fly_around"]
    assert result.decisions[0].building_id == "tower"
    # Around a 60 m block with 5 m safety: not much longer than the straight line.
    assert result.length_m < 500 + 120 + 60


def test_low_block_under_cruise_altitude_is_no_obstacle() -> None:
    block = Building(box(200, -100, 260, 100), 40.0, "low")
    result = _assert_verified(_plan([block], (0, 0, 0), (500, 0, 0)), [block], VTOL)
    assert [d.action for d in result.decisions] == ["direct"]


def test_long_wall_below_the_ceiling_is_flown_over() -> None:
    wall = Building(box(240, -800, 260, 800), 70.0, "wall")
    result = _assert_verified(_plan([wall], (0, 0, 0), (500, 0, 0)), [wall], VTOL)
    assert [d.action for d in result.decisions] == ["fly_over"]
    assert result.report.max_altitude_m >= 70.0 + 5.0


def test_without_fly_over_the_wall_is_flown_around() -> None:
    wall = Building(box(240, -300, 260, 300), 70.0, "wall")
    params = PlanningParams(
        cruise_altitude_m=60.0,
        max_altitude_m=90.0,
        safety_distance_m=5.0,
        time_budget_s=5.0,
        allow_fly_over=False,
    )
    result = _assert_verified(
        _plan([wall], (0, 0, 0), (500, 0, 0), params=params), [wall], VTOL, params
    )
    assert {d.action for d in result.decisions} == {"fly_around"}
    assert result.report.max_altitude_m == pytest.approx(60.0)


def test_fixed_wing_climbs_and_descends_within_its_pitch_limits() -> None:
    tower = Building(box(300, -30, 360, 30), 150.0, "tower")
    result = _assert_verified(
        _plan([tower], (0, 0, 0), (700, 0, 0), FIXED_WING), [tower], FIXED_WING
    )
    assert result.report.max_pitch_deg <= FIXED_WING.max_climb_deg + 0.5
    assert result.report.min_pitch_deg >= -FIXED_WING.max_descent_deg - 0.5
    np.testing.assert_allclose(result.samples[-1], [700, 0, 0])


def test_start_inside_the_safety_zone_is_refused_with_the_building() -> None:
    shed = Building(box(0, 0, 10, 10), 8.0, "shed")
    result = _plan([shed], (12, 5, 0), (400, 0, 0))
    assert isinstance(result, LegFailure)
    assert result.reason is FailureReason.START_IN_SAFETY_ZONE
    assert result.building_id == "shed"


def test_goal_inside_a_building_is_refused() -> None:
    shed = Building(box(390, -10, 410, 10), 8.0, "shed")
    result = _plan([shed], (0, 0, 0), (400, 0, 0))
    assert isinstance(result, LegFailure)
    assert result.reason is FailureReason.GOAL_IN_SAFETY_ZONE


def test_goal_in_a_closed_courtyard_of_a_tower_is_blocked() -> None:
    ring = Polygon(
        Point(0, 0).buffer(120).exterior.coords, [Point(0, 0).buffer(60).exterior.coords]
    )
    tower = Building(ring, 150.0, "ring")
    result = _plan([tower], (400, 0, 0), (0, 0, 0))
    assert isinstance(result, LegFailure)
    assert result.reason is FailureReason.BLOCKED


def test_a_courtyard_under_the_ceiling_is_reached_over_the_roof() -> None:
    ring = Polygon(
        Point(0, 0).buffer(120).exterior.coords, [Point(0, 0).buffer(60).exterior.coords]
    )
    block = Building(ring, 50.0, "ring")
    result = _assert_verified(_plan([block], (400, 0, 0), (0, 0, 0)), [block], VTOL)
    assert result.report.min_clearance_m >= 5.0


def test_above_the_ceiling_is_refused() -> None:
    result = _plan([], (0, 0, 0), (100, 0, 120))
    assert isinstance(result, LegFailure)
    assert result.reason is FailureReason.ABOVE_MAX_ALTITUDE


def test_paper_strategy_also_returns_verified_legs() -> None:
    towers = [
        Building(
            box(150 + 120 * i, -40 + 25 * (i % 2), 200 + 120 * i, 20 + 25 * (i % 2)), 95.0, f"t{i}"
        )
        for i in range(4)
    ]
    for strategy in (Strategy.PAPER, Strategy.ENERGY):
        result = _plan(towers, (0, 0, 0), (700, 0, 0), strategy=strategy)
        _assert_verified(result, towers, VTOL)


def test_energy_strategy_is_never_worse_than_the_paper() -> None:
    towers = [
        Building(
            box(150 + 120 * i, -40 + 25 * (i % 2), 200 + 120 * i, 20 + 25 * (i % 2)),
            70.0 + 10 * i,
            f"t{i}",
        )
        for i in range(4)
    ]
    paper = _plan(towers, (0, 0, 0), (700, 0, 0), strategy=Strategy.PAPER)
    energy = _plan(towers, (0, 0, 0), (700, 0, 0), strategy=Strategy.ENERGY)
    assert isinstance(paper, LegResult) and isinstance(energy, LegResult)
    assert energy.energy_wh <= paper.energy_wh * 1.01


def test_heavier_payload_costs_more_energy() -> None:
    index = ObstacleIndex([])
    light = plan_leg((0, 0, 0), (300, 0, 0), index, VTOL, PARAMS, 0.0)
    heavy = plan_leg((0, 0, 0), (300, 0, 0), index, VTOL, PARAMS, 4.0)
    assert isinstance(light, LegResult) and isinstance(heavy, LegResult)
    ratio = VTOL.mass_kg(4.0) / VTOL.mass_kg(0.0)
    assert heavy.energy_wh == pytest.approx(light.energy_wh * ratio)


def test_payload_over_the_maximum_is_a_caller_error() -> None:
    with pytest.raises(ValueError):
        plan_leg((0, 0, 0), (300, 0, 0), ObstacleIndex([]), VTOL, PARAMS, 99.0)


def test_tiny_budget_gives_a_typed_failure_not_a_path() -> None:
    towers = [
        Building(
            box(100 + 40 * i, -200 + 37 * (i % 7), 120 + 40 * i, -150 + 37 * (i % 7)),
            120.0,
            f"t{i}",
        )
        for i in range(20)
    ]
    params = PlanningParams(time_budget_s=1e-6)
    result = _plan(towers, (0, 0, 0), (1000, 0, 0), params=params)
    if isinstance(result, LegFailure):
        assert result.reason is FailureReason.BUDGET_EXHAUSTED
    else:
        _assert_verified(result, towers, VTOL, params)


def test_leg_is_deterministic() -> None:
    tower = Building(box(200, -30, 260, 30), 150.0, "tower")
    a = _plan([tower], (0, 0, 0), (500, 10, 0))
    b = _plan([tower], (0, 0, 0), (500, 10, 0))
    assert isinstance(a, LegResult) and isinstance(b, LegResult)
    np.testing.assert_array_equal(a.samples, b.samples)
    assert math.isclose(a.energy_wh, b.energy_wh)


@pytest.mark.parametrize("vehicle", [VTOL, FIXED_WING], ids=["vtol", "fixed_wing"])
def test_coinciding_start_and_goal_is_an_empty_leg(vehicle: Vehicle) -> None:
    result = _assert_verified(_plan([], (10, 10, 0), (10, 10, 0), vehicle), [], vehicle)
    assert result.length_m == 0.0 and result.energy_wh == 0.0


def test_fixed_wing_short_hop_climbs_instead_of_skimming_the_ground() -> None:
    result = _assert_verified(_plan([], (0, 0, 0), (1, 0, 0), FIXED_WING), [], FIXED_WING)
    assert result.report.max_altitude_m >= PARAMS.cruise_altitude_m - 1e-6


def test_an_unknown_strategy_is_a_caller_error() -> None:
    with pytest.raises(ValueError, match="unknown strategy"):
        plan_leg((0, 0, 0), (300, 0, 0), ObstacleIndex([]), VTOL, PARAMS, strategy="greedy")  # type: ignore[arg-type]


def _yard(cx: float, cy: float, name: str) -> list[Building]:
    """Four 40 m walls round a 30 m x 30 m yard centred on (cx, cy): lower than the cruise
    altitude, so a vertical take-off vehicle climbs out of it, but closed to every straight
    slope and too small for the helix of a 10 m turning radius."""
    half, wall = 15.0, 10.0
    outlines = [
        box(cx - half - wall, cy + half, cx + half + wall, cy + half + wall),
        box(cx - half - wall, cy - half - wall, cx + half + wall, cy - half),
        box(cx - half - wall, cy - half, cx - half, cy + half),
        box(cx + half, cy - half, cx + half + wall, cy + half),
    ]
    return [Building(outline, 40.0, f"{name}-{i}") for i, outline in enumerate(outlines)]


def test_a_fixed_wing_pad_in_a_yard_has_no_room_to_climb_out() -> None:
    walls = _yard(0.0, 0.0, "yard")
    result = _plan(walls, (0, 0, 0), (600, 0, 0), FIXED_WING)
    assert isinstance(result, LegFailure), result
    assert result.reason is FailureReason.NO_ROOM_TO_CLIMB_OUT
    assert result.building_id is not None and result.building_id.startswith("yard-")
    _assert_verified(_plan(walls, (0, 0, 0), (600, 0, 0)), walls, VTOL)


def test_a_fixed_wing_goal_in_a_yard_has_no_room_to_glide_in() -> None:
    walls = _yard(600.0, 0.0, "yard")
    result = _plan(walls, (0, 0, 0), (600, 0, 0), FIXED_WING)
    assert isinstance(result, LegFailure), result
    assert result.reason is FailureReason.NO_ROOM_TO_GLIDE_IN
    assert result.building_id is not None and result.building_id.startswith("yard-")


def test_a_fixed_wing_goal_walled_in_above_the_ceiling_is_blocked_en_route() -> None:
    ring = Polygon(
        Point(0, 0).buffer(120).exterior.coords, [Point(0, 0).buffer(60).exterior.coords]
    )
    tower = Building(ring, 150.0, "ring")
    result = _plan([tower], (400, 0, 0), (0, 0, 0), FIXED_WING)
    assert isinstance(result, LegFailure)
    assert result.reason is FailureReason.BLOCKED
