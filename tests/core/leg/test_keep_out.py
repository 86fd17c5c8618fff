"""The checker's extension point, end to end: a leg keeps out of a `KeepOut` (here a no-fly
prism, as a restriction volume will be) with no building in sight."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Point, box

from core import FloatArray, LegResult, ObstacleIndex, PlanningParams, Vehicle, plan_leg

PARAMS = PlanningParams(time_budget_s=5.0)


@dataclass(frozen=True)
class NoFlyPrism:
    """A rectangle kept out of from the ground up to `ceiling_m`."""

    x0: float
    y0: float
    x1: float
    y1: float
    ceiling_m: float

    @property
    def outline(self) -> shapely.Polygon:
        return box(self.x0, self.y0, self.x1, self.y1)

    def point_clear(self, point: tuple[float, float, float]) -> bool:
        return point[2] >= self.ceiling_m or not self.outline.intersects(Point(point[:2]))

    def segment_clear(self, p0: tuple[float, float, float], p1: tuple[float, float, float]) -> bool:
        if min(p0[2], p1[2]) >= self.ceiling_m:
            return True
        return not self.outline.intersects(LineString([p0[:2], p1[:2]]))

    def samples_clear(self, samples: FloatArray) -> bool:
        below = samples[:, 2] < self.ceiling_m
        inside = shapely.intersects_xy(self.outline, samples[:, 0], samples[:, 1])
        return not bool(np.any(below & inside))

    def corners(self, altitude_m: float, margin_m: float) -> Sequence[tuple[float, float]]:
        if altitude_m >= self.ceiling_m:
            return []
        m = margin_m
        return [
            (self.x0 - m, self.y0 - m),
            (self.x1 + m, self.y0 - m),
            (self.x1 + m, self.y1 + m),
            (self.x0 - m, self.y1 + m),
        ]


@pytest.mark.parametrize("vertical_takeoff", [True, False], ids=["vtol", "fixed_wing"])
def test_a_no_fly_prism_on_the_straight_line_is_flown_around(vertical_takeoff: bool) -> None:
    zone = NoFlyPrism(200.0, -60.0, 300.0, 40.0, 1000.0)
    vehicle = Vehicle(vertical_takeoff=vertical_takeoff)
    result = plan_leg((0, 0, 0), (500, 0, 0), ObstacleIndex([]), vehicle, PARAMS, keep_out=(zone,))
    assert isinstance(result, LegResult), result
    assert zone.samples_clear(result.samples)
    free = plan_leg((0, 0, 0), (500, 0, 0), ObstacleIndex([]), vehicle, PARAMS)
    assert isinstance(free, LegResult) and not zone.samples_clear(free.samples)


def test_a_no_fly_prism_under_the_cruise_altitude_is_flown_over() -> None:
    zone = NoFlyPrism(200.0, -60.0, 300.0, 40.0, 30.0)
    result = plan_leg(
        (0, 0, 0), (500, 0, 0), ObstacleIndex([]), Vehicle(), PARAMS, keep_out=(zone,)
    )
    assert isinstance(result, LegResult) and zone.samples_clear(result.samples)
    assert result.length_m == pytest.approx(500 + 2 * 60, rel=1e-6)
