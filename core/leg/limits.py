"""How long a leg may be: the bound on the work one leg can cause.

Vehicles and options lie within their documented ranges (`core.model.VEHICLE_BOUNDS`,
`PLANNING_BOUNDS`), but even within them a path is sampled every metre or less and verified
sample by sample, so its length is the work (and the memory) it costs. A leg longer than
`max_length_m` is not sampled at all: the planner answers `path_too_long` with both figures.
The limit is the lesser of two:

- against the straight distance: `MAX_PATH_STRETCH` times the leg's reference length (across,
  plus the climb to cruise altitude and the descent from it at the pitch limits, which any
  fixed-wing path must fly), plus `TURN_ALLOWANCE` full turns of the larger turning radius
  (helices, loops and the Dubins turns at the ends of a short hop);
- against the size of one answer: `MAX_LEG_SAMPLES` samples at the step the leg is sampled at.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from core.model import PlanningParams, Vehicle

MAX_PATH_STRETCH = 10.0
"""A path may be at most this many times the leg's reference length (plus the turn
allowance). Detours round a city's blocks stay under 3 times; a runaway (a helix of thousands
of loops, a detour round a whole city) is refused before it is sampled."""

TURN_ALLOWANCE = 4
"""Full turns of the larger turning radius allowed on top of the stretch: a short hop of a
fixed-wing vehicle may need a helix at each end and a turn round to its goal."""

MAX_LEG_SAMPLES = 200_000
"""Most samples one leg may have: 200 km at the 1 m step the service uses (about 6 MB of
GeoJSON, 5 MB of samples and 20 MB of verification points)."""

SAMPLES_PER_RADIUS = 0.25
"""Flyable paths are sampled at most a quarter of the smaller turning radius apart: the
polyline's chords then stay within the vehicle's limits as the verifier measures them."""


def sample_step_m(vehicle: Vehicle, step_m: float) -> float:
    """The step a flyable path is sampled at: `step_m`, or finer for tight turning radii."""
    return min(
        step_m, SAMPLES_PER_RADIUS * min(vehicle.min_turn_radius_m, vehicle.min_vertical_radius_m)
    )


def reference_length_m(
    start: Sequence[float], goal: Sequence[float], vehicle: Vehicle, cruise_altitude_m: float
) -> float:
    """The leg across, plus the climb to `cruise_altitude_m` and the descent from it (along
    the slope at the pitch limits for a fixed-wing vehicle, straight up and down for a
    vertical take-off one)."""
    across = math.hypot(goal[0] - start[0], goal[1] - start[1])
    up = max(0.0, cruise_altitude_m - float(start[2]))
    down = max(0.0, cruise_altitude_m - float(goal[2]))
    if not vehicle.vertical_takeoff:
        up /= math.sin(vehicle.max_climb_rad)
        down /= math.sin(vehicle.max_descent_rad)
    return max(math.dist(start[:3], goal[:3]), across + up + down)


def max_length_m(
    start: Sequence[float], goal: Sequence[float], vehicle: Vehicle, params: PlanningParams
) -> float:
    """The longest path the leg from `start` to `goal` may have (see the module docstring)."""
    radius = max(vehicle.min_turn_radius_m, vehicle.min_vertical_radius_m)
    stretched = (
        MAX_PATH_STRETCH * reference_length_m(start, goal, vehicle, params.cruise_altitude_m)
        + TURN_ALLOWANCE * 2.0 * math.pi * radius
    )
    sampled = MAX_LEG_SAMPLES * sample_step_m(vehicle, params.sample_step_m)
    return min(stretched, sampled)


class PathTooLongError(Exception):
    """A flyable path longer than the leg may be: found, but never sampled."""

    def __init__(self, length_m: float, max_length_m: float) -> None:
        super().__init__(
            f"the only flyable path found is {length_m:.0f} m long; this leg may be at most "
            f"{max_length_m:.0f} m (the straight distance, climbs and turns allowed for, or "
            f"{MAX_LEG_SAMPLES} samples)"
        )
        self.length_m = length_m
        self.max_length_m = max_length_m
