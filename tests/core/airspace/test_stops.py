"""check_stop: the one judgement of whether a point is usable as a stop (start, goal, depot,
customer, station), shared by the planner and the service."""

from __future__ import annotations

import pytest
from shapely.geometry import box

from core import Building, ObstacleIndex, check_stop
from core.airspace.stops import VERIFY_SLACK_M

SHED = Building(box(0, 0, 10, 10), 8.0, "shed")


@pytest.mark.parametrize(
    ("x", "usable"),
    [(15.0 + VERIFY_SLACK_M - 0.01, False), (15.0 + VERIFY_SLACK_M + 0.01, True)],
)
def test_a_stop_keeps_the_safety_distance_and_the_verifiers_slack(x: float, usable: bool) -> None:
    stop = check_stop(ObstacleIndex([SHED]), (x, 5.0, 0.0), 5.0)
    assert stop.usable is usable
    assert stop.clearance_m == pytest.approx(x - 10.0)
    assert stop.building_id == "shed"


def test_a_stop_over_the_roof_counts_its_height() -> None:
    assert check_stop(ObstacleIndex([SHED]), (5.0, 5.0, 14.0), 5.0).usable
    assert not check_stop(ObstacleIndex([SHED]), (5.0, 5.0, 12.0), 5.0).usable


def test_a_stop_far_from_every_building_names_none() -> None:
    stop = check_stop(ObstacleIndex([SHED]), (100.0, 100.0, 0.0), 5.0)
    assert stop.usable and stop.building_id is None and stop.clearance_m == pytest.approx(6.0)
