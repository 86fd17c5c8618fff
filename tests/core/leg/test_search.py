"""The waypoint search on its own, over random scenes: every path it returns is one the
airspace checker passes, flies within the vehicle's slopes, stays between the cruise altitude
and the ceiling and ends over the goal, and it is deterministic. (No brute force spans the
search's candidate space; the paper's depth-first order over the same candidates is the
comparison, and it shows a gap, pinned below.)"""

from __future__ import annotations

import itertools
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core import AirspaceChecker, FailureReason, Margins, Strategy, Vehicle
from core.energy import energy_rates
from core.leg.search import (
    SLOPE_USE,
    LegSearch,
    Point3,
    SearchFailure,
    SearchGoal,
    SearchResult,
    SearchSettings,
)
from tests.support.scenes import Scene, scene, scenes

SEARCHES = settings(max_examples=40, deadline=None, derandomize=True)
CRUISE_M, CEILING_M = 60.0, 150.0
VEHICLE = Vehicle()


def _search(
    scene: Scene, strategy: Strategy, fly_over: bool
) -> tuple[AirspaceChecker, SearchResult | SearchFailure]:
    margins = Margins.for_search(1.0, 0.3 * VEHICLE.min_turn_radius_m)
    checker = AirspaceChecker.for_leg(
        scene.index.layer(5.0), margins, CEILING_M, scene.start, scene.goal
    )
    settings_ = SearchSettings(
        vehicle=VEHICLE,
        payload_kg=0.0,
        cruise_altitude_m=CRUISE_M,
        allow_fly_over=fly_over,
        strategy=strategy,
        deadline=math.inf,
        max_expansions=4000,
    )
    (sx, sy, _), (gx, gy, gz) = scene.start, scene.goal
    search = LegSearch(
        checker,
        scene.index.building_ids,
        (sx, sy, CRUISE_M),
        SearchGoal(gx, gy, gz, column=True),
        settings_,
        climb_over_start=True,
    )
    return checker, search.run()


def _energy_wh(points: tuple[Point3, ...]) -> float:
    rates = energy_rates(VEHICLE, 0.0)
    return sum(
        rates.segment_wh(math.hypot(b[0] - a[0], b[1] - a[1]), b[2] - a[2])
        for a, b in itertools.pairwise(points)
    )


@SEARCHES
@given(scenes(min_buildings=2, max_buildings=12), st.sampled_from(list(Strategy)), st.booleans())
def test_every_searched_path_is_clear_flyable_and_ends_over_the_goal(
    scene: Scene, strategy: Strategy, fly_over: bool
) -> None:
    checker, found = _search(scene, strategy, fly_over)
    if isinstance(found, SearchFailure):
        assert found.reason is FailureReason.BLOCKED
        return
    points = found.points
    assert points[0] == (scene.start[0], scene.start[1], CRUISE_M)
    assert points[-1][:2] == scene.goal[:2]
    climb = math.tan(SLOPE_USE * VEHICLE.max_climb_rad)
    descent = math.tan(SLOPE_USE * VEHICLE.max_descent_rad)
    for a, b in itertools.pairwise(points):
        assert checker.segment_clear(a, b)
        run = math.hypot(b[0] - a[0], b[1] - a[1])
        rise = b[2] - a[2]
        if run < 1e-9:  # straight up, only over the start
            assert a[:2] == scene.start[:2] and rise > 0
        else:
            assert rise <= climb * run + 1e-6 and -rise <= descent * run + 1e-6
    for p in points:
        assert CRUISE_M - 1e-9 <= p[2] < CEILING_M
        assert not set(checker.envelopes_holding(p)) - checker.exempt
    ids = set(scene.index.building_ids)
    assert all(d.building_id is None or d.building_id in ids for d in found.decisions)
    _, again = _search(scene, strategy, fly_over)
    assert isinstance(again, SearchResult) and again.points == points


@pytest.mark.xfail(
    strict=True,
    reason="known gap: best first returns the cheapest candidate path before string pulling "
    "(here 16.7 Wh against the paper's 43.4 Wh), but pulled taut the paper's winding path ends "
    "cheaper (12.0 Wh against 16.7 Wh); on 1,200 random scenes the paper's order ended cheaper "
    "on 25 (2 %)",
)
def test_best_first_on_energy_is_never_worse_than_the_papers_order() -> None:
    scene_ = scene(45, 25, tall_share=0.6)
    assert scene_ is not None
    _, energy = _search(scene_, Strategy.ENERGY, fly_over=False)
    _, paper = _search(scene_, Strategy.PAPER, fly_over=False)
    assert isinstance(energy, SearchResult) and isinstance(paper, SearchResult)
    assert _energy_wh(energy.points) <= _energy_wh(paper.points) * (1 + 1e-9)
