"""Whether the ends of a fixed-wing leg have room to climb out and to glide in.

A fixed-wing vehicle leaves its start on a straight climb within its pitch limit where one fits
(shortest), or in a helix over the start where none does (climbing turns of its turning
radius); it reaches its goal likewise. Searching for a straight climb-out or glide-in where no
slope fits in any direction only wastes the budget, so the planner looks first
(`EndRoom.survey`) and skips those attempts.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from core.airspace.checker import OVER_TOP_M, AirspaceChecker, Margins, hard_margin_m
from core.airspace.obstacles import EnvelopeLayer
from core.leg.search import SLOPE_USE
from core.model import PlanningParams, Vehicle

SLOPE_DIRECTIONS = 16
"""Directions (evenly spread) in which a straight slope is tried."""
SLOPE_MARGIN_RADII = 0.3
"""Margin a slope keeps beyond the hard margin, in turning radii: the narrowest attempt's."""


def slope_fits(
    checker: AirspaceChecker,
    point: Sequence[float],
    cruise_m: float,
    vehicle: Vehicle,
    *,
    climbing: bool,
) -> bool:
    """Whether a straight climb from `point` to cruise altitude (or a glide down to it) fits
    in at least one of a few directions, clear by `checker`."""
    rise = cruise_m - float(point[2])
    if rise <= 1e-6:
        return True
    limit = vehicle.max_climb_rad if climbing else vehicle.max_descent_rad
    slope = math.tan(SLOPE_USE * limit)
    run = rise / slope + 2.0 * vehicle.min_vertical_radius_m * math.tan(0.5 * limit)
    for k in range(SLOPE_DIRECTIONS):
        angle = 2.0 * math.pi * k / SLOPE_DIRECTIONS
        far = (point[0] + run * math.cos(angle), point[1] + run * math.sin(angle), cruise_m)
        if checker.segment_clear(point, far):
            return True
    return False


@dataclass
class EndRoom:
    """What is known about room at the ends of one leg: whether a straight climb-out from the
    start and a straight glide-in to the goal fit (always, for a vertical take-off vehicle,
    which needs neither)."""

    climb_slope: bool = True
    glide_slope: bool = True

    @classmethod
    def survey(
        cls,
        layer: EnvelopeLayer,
        start: Sequence[float],
        goal: Sequence[float],
        vehicle: Vehicle,
        params: PlanningParams,
    ) -> EndRoom:
        if vehicle.vertical_takeoff:
            return cls()
        hard = hard_margin_m(params.sample_step_m)
        margin = hard + SLOPE_MARGIN_RADII * vehicle.min_turn_radius_m
        checker = AirspaceChecker(
            layer, Margins(margin, margin, hard + OVER_TOP_M), params.max_altitude_m
        )
        cruise = params.cruise_altitude_m
        return cls(
            climb_slope=slope_fits(checker, start, cruise, vehicle, climbing=True),
            glide_slope=slope_fits(checker, goal, cruise, vehicle, climbing=False),
        )
