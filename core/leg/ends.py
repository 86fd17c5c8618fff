"""Whether the ends of a fixed-wing leg have room to climb out and to glide in.

A fixed-wing vehicle leaves its start on a straight climb within its pitch limit where one fits
(shortest), or in a helix over the start where none does (climbing turns of its turning
radius); it reaches its goal likewise. Searching for a straight climb-out or glide-in where no
slope fits in any direction only wastes the budget, so the planner looks first
(`EndRoom.survey`) and skips those attempts. What the attempts then show about the helices
(`EndRoom.record_touching`) tells a leg that fails for want of room at an end
(`no_room_to_climb_out`, `no_room_to_glide_in`) from one blocked en route.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from core.airspace.checker import OVER_TOP_M, AirspaceChecker, KeepOut, Margins, hard_margin_m
from core.airspace.obstacles import EnvelopeLayer
from core.leg.search import SLOPE_USE
from core.model import FailureReason, FloatArray, LegFailure, PlanningParams, Vehicle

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
class _HelixEvidence:
    """What the helices tried over one end showed."""

    tried: int = 0
    clear: bool = False
    building: int | None = None
    """Index of the building the last touching helix came too close to."""

    def add(self, checker: AirspaceChecker, part: FloatArray) -> None:
        self.tried += 1
        if checker.samples_clear(part):
            self.clear = True
            return
        envelope = checker.first_touched(part)
        if envelope is not None:
            self.building = int(checker.layer.owner[envelope])


@dataclass
class EndRoom:
    """What is known about room at the ends of one fixed-wing leg: whether a straight climb-out
    from the start and a straight glide-in to the goal fit (always, for a vertical take-off
    vehicle, which needs neither), and what the helices tried over each end showed.

    An end has no room when no straight slope fits there and every helix tried over it came
    too close to a building before reaching cruise altitude (at least one having been tried):
    a leg that fails for that reason says which end, so an operator knows to move the pad."""

    climb_slope: bool = True
    glide_slope: bool = True
    climb_helices: _HelixEvidence = field(default_factory=_HelixEvidence)
    glide_helices: _HelixEvidence = field(default_factory=_HelixEvidence)

    @classmethod
    def survey(
        cls,
        layer: EnvelopeLayer,
        start: Sequence[float],
        goal: Sequence[float],
        vehicle: Vehicle,
        params: PlanningParams,
        keep_out: Sequence[KeepOut] = (),
    ) -> EndRoom:
        if vehicle.vertical_takeoff:
            return cls()
        hard = hard_margin_m(params.sample_step_m)
        margin = hard + SLOPE_MARGIN_RADII * vehicle.min_turn_radius_m
        checker = AirspaceChecker(
            layer,
            Margins(margin, margin, hard + OVER_TOP_M),
            params.max_altitude_m,
            keep_out=keep_out,
        )
        cruise = params.cruise_altitude_m
        return cls(
            climb_slope=slope_fits(checker, start, cruise, vehicle, climbing=True),
            glide_slope=slope_fits(checker, goal, cruise, vehicle, climbing=False),
        )

    def record_touching(
        self,
        checker: AirspaceChecker,
        samples: FloatArray,
        cruise_m: float,
        *,
        helix_over_start: bool,
        helix_over_goal: bool,
    ) -> None:
        """Note where a flyable path with a helix over an end came too close to a building:
        in its climb over the start (the samples before it first reaches cruise altitude), in
        its descent over the goal (after it last leaves it), or elsewhere."""
        at_cruise = np.flatnonzero(samples[:, 2] >= cruise_m - 1e-6)
        if len(at_cruise) == 0:
            return
        if helix_over_start:
            self.climb_helices.add(checker, samples[: at_cruise[0] + 1])
        if helix_over_goal:
            self.glide_helices.add(checker, samples[at_cruise[-1] :])

    @property
    def no_room_to_climb_out(self) -> bool:
        helices = self.climb_helices
        return not self.climb_slope and helices.tried > 0 and not helices.clear

    @property
    def no_room_to_glide_in(self) -> bool:
        helices = self.glide_helices
        return not self.glide_slope and helices.tried > 0 and not helices.clear

    def explain(self, blocked: LegFailure, building_ids: Sequence[str]) -> LegFailure:
        """`blocked` (the last attempt's failure), or, where an end showed no room, the
        failure that names that end and the building beside it."""
        if blocked.reason is not FailureReason.BLOCKED:
            return blocked
        climb, glide = self.no_room_to_climb_out, self.no_room_to_glide_in
        if climb:
            reason, building = FailureReason.NO_ROOM_TO_CLIMB_OUT, self.climb_helices.building
            message = (
                "no room to climb out of the start: no straight climb to cruise altitude fits "
                "in any direction and every helix over it comes too close to a building or "
                "rises above the ceiling" + (" (nor to glide in to the goal)" if glide else "")
            )
        elif glide:
            reason, building = FailureReason.NO_ROOM_TO_GLIDE_IN, self.glide_helices.building
            message = (
                "no room to glide in to the goal: no straight glide from cruise altitude fits "
                "in any direction and every helix over it comes too close to a building or "
                "rises above the ceiling"
            )
        else:
            return blocked
        building_id = building_ids[building] if building is not None else None
        return LegFailure(reason, message, building_id, blocked.decisions)
