"""Legs and plans round restriction volumes: flown around, under, in their time windows, and
never through one (hypothesis with random volumes)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from shapely.geometry import box

from core.airspace.obstacles import ObstacleIndex
from core.airspace.restrictions import Restriction
from core.model import Building, KeepOutVolume, LegFailure, LegResult, PlanningParams, Vehicle
from core.routing.restricted import (
    plan_deliveries_in_window,
    plan_leg_in_window,
    plan_restricted_leg,
)
from core.routing.types import Customer, DeliveryJob, RoutingOptions

PARAMS = PlanningParams(time_budget_s=5.0)
EMPTY = ObstacleIndex([])
START, GOAL = (0.0, 0.0, 0.0), (500.0, 0.0, 0.0)
CYLINDER = KeepOutVolume(shapely.Point(250, 0).buffer(60, quad_segs=16), 0.0, math.inf, "tfr")


def _inside(samples: np.ndarray, volume: KeepOutVolume) -> bool:
    """Whether any point of the polyline, densified to 0.1 m, is strictly inside the volume:
    a check written apart from the module's own."""
    dense = [samples[:1]]
    for a, b in itertools.pairwise(samples):
        n = max(1, math.ceil(math.dist(a, b) / 0.1))
        dense.append(a + np.linspace(0, 1, n + 1)[1:, None] * (b - a))
    points = np.vstack(dense)
    xy_in = shapely.contains_xy(volume.footprint, points[:, 0], points[:, 1])
    z_in = (points[:, 2] > volume.floor_m) & (points[:, 2] < volume.ceiling_m)
    return bool(np.any(xy_in & z_in))


@pytest.mark.parametrize("vertical_takeoff", [True, False], ids=["vtol", "fixed_wing"])
def test_a_no_fly_cylinder_on_the_straight_line_is_flown_around(vertical_takeoff: bool) -> None:
    vehicle = Vehicle(vertical_takeoff=vertical_takeoff)
    leg = plan_restricted_leg(START, GOAL, EMPTY, vehicle, PARAMS, 0.0, [CYLINDER])
    assert isinstance(leg, LegResult), leg
    assert not _inside(leg.samples, CYLINDER)
    # Round it, at least the safety distance off: no sample comes closer sideways.
    off = shapely.distance(CYLINDER.footprint, shapely.points(leg.samples[:, :2]))
    assert off.min() >= PARAMS.safety_distance_m - 1e-6
    assert any("'tfr'" in d.reason for d in leg.decisions)
    free = plan_restricted_leg(START, GOAL, EMPTY, vehicle, PARAMS, 0.0, [])
    assert isinstance(free, LegResult) and _inside(free.samples, CYLINDER)


def test_an_altitude_limit_over_the_way_is_flown_under() -> None:
    limit = KeepOutVolume(box(150, -400, 350, 400), 40.0, math.inf, "stadium")
    leg = plan_restricted_leg(START, GOAL, EMPTY, Vehicle(), PARAMS, 0.0, [limit])
    assert isinstance(leg, LegResult), leg
    assert not _inside(leg.samples, limit)
    assert leg.samples[:, 2].max() < 40.0 - PARAMS.safety_distance_m
    assert leg.length_m < 600.0  # under, not round 800 m of it
    assert any("under it" in d.reason for d in leg.decisions)


def test_an_altitude_limit_too_low_to_fly_under_is_flown_around() -> None:
    limit = KeepOutVolume(box(150, -100, 350, 100), 12.0, math.inf, "low")
    leg = plan_restricted_leg(START, GOAL, EMPTY, Vehicle(), PARAMS, 0.0, [limit])
    assert isinstance(leg, LegResult), leg
    assert not _inside(leg.samples, limit)
    assert np.abs(leg.samples[:, 1]).max() > 100.0


def test_a_volume_under_the_cruise_altitude_is_flown_over_without_a_detour() -> None:
    low = KeepOutVolume(box(150, -100, 350, 100), 0.0, 30.0, "low")
    leg = plan_restricted_leg(START, GOAL, EMPTY, Vehicle(), PARAMS, 0.0, [low])
    assert isinstance(leg, LegResult) and not _inside(leg.samples, low)
    assert leg.length_m == pytest.approx(500.0 + 2 * PARAMS.cruise_altitude_m, rel=1e-6)


def test_a_volume_active_only_later_is_ignored_now_and_avoided_then() -> None:
    later = Restriction(CYLINDER, active_from_s=3600.0, active_until_s=7200.0)
    now, kept = plan_leg_in_window(START, GOAL, EMPTY, Vehicle(), PARAMS, 0.0, [later], 0.0)
    assert isinstance(now, LegResult) and _inside(now.samples, CYLINDER)
    assert kept.volumes == ()
    then, kept = plan_leg_in_window(START, GOAL, EMPTY, Vehicle(), PARAMS, 0.0, [later], 3600.0)
    assert isinstance(then, LegResult) and not _inside(then.samples, CYLINDER)
    assert kept.volumes == (CYLINDER,)
    # Within the margin before it starts, it counts already.
    soon, _ = plan_leg_in_window(START, GOAL, EMPTY, Vehicle(), PARAMS, 0.0, [later], 3500.0)
    assert isinstance(soon, LegResult) and not _inside(soon.samples, CYLINDER)


def test_a_plan_keeps_every_leg_out_of_the_volumes_active_while_it_is_flown() -> None:
    job = DeliveryJob(
        0.0,
        0.0,
        (Customer("a", 500.0, 0.0, 1.0), Customer("b", 0.0, 500.0, 1.0)),
    )
    wall = KeepOutVolume(box(240, -150, 260, 150), 0.0, math.inf, "wall")
    options = RoutingOptions(time_budget_s=20.0)
    plan, kept = plan_deliveries_in_window(
        job, EMPTY, Vehicle(), PARAMS, options, [Restriction(CYLINDER), Restriction(wall)], 0.0
    )
    assert not plan.unserved
    assert set(kept.volumes) == {CYLINDER, wall}
    legs = [leg for trip in plan.trips for leg in trip.legs]
    assert legs and all(not _inside(leg.samples, v) for leg in legs for v in (CYLINDER, wall))
    assert plan.total_duration_s <= kept.horizon_s


def _volume(
    kind: str, x: float, y: float, size: float, floor: float, height: float
) -> KeepOutVolume:
    footprint = (
        shapely.Point(x, y).buffer(size, quad_segs=8)
        if kind == "circle"
        else box(x - size, y - size / 2, x + size, y + size / 2)
    )
    return KeepOutVolume(footprint, floor, floor + height, f"{kind}-{x:.0f}-{y:.0f}")


volumes_strategy = st.lists(
    st.builds(
        _volume,
        st.sampled_from(["circle", "box"]),
        st.floats(80, 520),
        st.floats(-200, 200),
        st.floats(10, 60),
        st.sampled_from([0.0, 20.0, 45.0]),
        st.sampled_from([15.0, 40.0, math.inf]),
    ),
    min_size=1,
    max_size=6,
)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(volumes=volumes_strategy, vertical=st.booleans())
def test_every_returned_path_is_clear_of_every_volume(
    volumes: list[KeepOutVolume], vertical: bool
) -> None:
    building = Building(box(300, 120, 340, 160), 50.0, "b")
    start, goal = (0.0, 0.0, 0.0), (600.0, 30.0, 0.0)
    params = PlanningParams(time_budget_s=3.0)
    leg = plan_restricted_leg(
        start,
        goal,
        ObstacleIndex([building]),
        Vehicle(vertical_takeoff=vertical),
        params,
        0.0,
        volumes,
    )
    if isinstance(leg, LegFailure):
        return  # walled in, or out of time: a typed failure, never a path through
    for volume in volumes:
        assert not _inside(leg.samples, volume), volume.id
