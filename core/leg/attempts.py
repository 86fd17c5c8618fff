"""The ways of flying a leg's ends that the planner tries, in order, and the quick test that
spares a fixed-wing vehicle the ones with no room for a straight slope."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from core.airspace.checker import AirspaceChecker
from core.leg.search import SLOPE_USE
from core.model import Vehicle


@dataclass(frozen=True)
class Attempt:
    """One way of flying the leg's ends, with the search margin (in turning radii).

    `start`: "vertical" (straight up), "climb" (a straight climb-out within the pitch limit) or
    "helix" (climbing turns over the start); `end`: "vertical", "glide" or "helix" likewise.
    `order` overrides the search strategy ("paper": depth first, which commits to a way
    through quickly where best-first search would exhaust its few expansions)."""

    start: str
    end: str
    factor: float
    order: str | None = None
    expansions: int = 0

    @property
    def column_goal(self) -> bool:
        return self.end != "glide"

    @property
    def over_start(self) -> bool:
        """Whether the vehicle can gain height over its start point without moving on."""
        return self.start != "climb"


VERTICAL_ATTEMPTS = tuple(Attempt("vertical", "vertical", f) for f in (0.3, 0.8, 1.6))
FIXED_WING_ATTEMPTS = (
    Attempt("climb", "glide", 0.3, expansions=250),
    Attempt("climb", "glide", 0.3, order="paper", expansions=250),
    Attempt("climb", "helix", 0.3, expansions=250),
    Attempt("helix", "glide", 0.3, expansions=250),
    Attempt("helix", "helix", 0.3),
    Attempt("climb", "glide", 0.8, expansions=250),
    Attempt("helix", "helix", 0.8),
    Attempt("helix", "helix", 1.6),
)
"""A fixed-wing vehicle first tries to climb out and glide in on straight slopes (shortest,
where there is room); then a helix at whichever end has no room for a slope; then helices at
both. Glides get few expansions: one that does not fit shows quickly."""


SLOPE_DIRECTIONS = 16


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
