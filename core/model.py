"""The planning core's data model: buildings, vehicles, parameters and leg results.

Everything here is a frozen dataclass that validates itself on construction, so a value that
reaches the planner is already known to be sane. Coordinates are local metres in a city's own
projection: x east, y north, z metres above the ground (AGL). Field names carry their units.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry import MultiPolygon, Polygon

FloatArray = NDArray[np.float64]

GRAVITY_MPS2 = 9.80665
"""Standard gravity (m/s^2), used by the energy model."""


def _require(condition: bool, message: str) -> None:
    if not condition:
        raise ValueError(message)


def _finite(name: str, value: float) -> None:
    _require(math.isfinite(value), f"{name} must be finite, got {value!r}")


@dataclass(frozen=True)
class Building:
    """A building: its footprint extruded from the ground to `height_m` (a prism).

    `footprint` is a valid, non-empty Polygon or MultiPolygon in local metres; holes are allowed.
    The prism, not any envelope around it, is what safety is judged against.
    """

    footprint: Polygon | MultiPolygon
    height_m: float
    id: str = ""

    def __post_init__(self) -> None:
        _require(
            isinstance(self.footprint, (Polygon, MultiPolygon)),
            "footprint must be a Polygon or MultiPolygon",
        )
        _require(not self.footprint.is_empty, f"building {self.id!r}: empty footprint")
        _require(shapely.is_valid(self.footprint), f"building {self.id!r}: invalid footprint")
        _finite("height_m", self.height_m)
        _require(self.height_m > 0, f"building {self.id!r}: height_m must be > 0")


@dataclass(frozen=True)
class Vehicle:
    """A delivery drone's profile.

    Defaults: the turning radii (10 m both ways), battery (1500 Wh) and fixed-wing reading follow
    the seed paper's Section 5.1.1. Its masses, speed, lift-to-drag ratio and efficiency come
    from its ref. [48], which is not available, so the defaults are those of a typical
    10-15 kg delivery multicopter: 7 kg airframe, 3 kg battery, 5 kg payload, 15 m/s cruise, an
    effective lift-to-drag ratio of 3 and 70 % end-to-end efficiency (about 0.02 Wh per metre
    loaded). Climb and descent are limited to 30 degrees (the paper gives no pitch limit, see
    ../shared/NOTES.md). No energy is recovered on descent unless `descent_recovery` > 0.
    With `vertical_takeoff` the drone climbs straight up to its transition altitude at the start
    of a leg and descends straight down at its end; without it, it climbs and descends within
    its pitch limits like a fixed-wing aircraft.
    """

    empty_mass_kg: float = 7.0
    battery_mass_kg: float = 3.0
    max_payload_kg: float = 5.0
    battery_wh: float = 1500.0
    cruise_speed_mps: float = 15.0
    lift_to_drag: float = 3.0
    efficiency: float = 0.7
    min_turn_radius_m: float = 10.0
    min_vertical_radius_m: float = 10.0
    max_climb_deg: float = 30.0
    max_descent_deg: float = 30.0
    descent_recovery: float = 0.0
    vertical_takeoff: bool = True

    def __post_init__(self) -> None:
        for name in (
            "empty_mass_kg",
            "battery_mass_kg",
            "battery_wh",
            "cruise_speed_mps",
            "lift_to_drag",
            "efficiency",
            "min_turn_radius_m",
            "min_vertical_radius_m",
            "max_climb_deg",
            "max_descent_deg",
        ):
            value = getattr(self, name)
            _finite(name, value)
            _require(value > 0, f"{name} must be > 0, got {value}")
        _finite("max_payload_kg", self.max_payload_kg)
        _require(self.max_payload_kg >= 0, "max_payload_kg must be >= 0")
        _require(self.efficiency <= 1, "efficiency must be <= 1")
        _require(self.max_climb_deg < 90, "max_climb_deg must be < 90")
        _require(self.max_descent_deg < 90, "max_descent_deg must be < 90")
        _finite("descent_recovery", self.descent_recovery)
        _require(0 <= self.descent_recovery <= 1, "descent_recovery must be within [0, 1]")

    def mass_kg(self, payload_kg: float) -> float:
        """Mass on board with `payload_kg` of parcels."""
        return self.empty_mass_kg + self.battery_mass_kg + payload_kg

    @property
    def max_climb_rad(self) -> float:
        return math.radians(self.max_climb_deg)

    @property
    def max_descent_rad(self) -> float:
        return math.radians(self.max_descent_deg)


@dataclass(frozen=True)
class PlanningParams:
    """Parameters of one planning call.

    Defaults follow the seed paper's Section 5.1.1 (cruise altitude 60 m, ceiling 90 m) and its
    real case (safety distance 5 m). `sample_step_m` is the arc-length step of the returned
    path (at most 2 m). `time_budget_s` bounds the planner's wall-clock time; running out is a
    typed failure, never a partial path. `allow_fly_over` switches fly-over off (Tables 5-6).
    """

    cruise_altitude_m: float = 60.0
    max_altitude_m: float = 90.0
    safety_distance_m: float = 5.0
    sample_step_m: float = 1.0
    time_budget_s: float = 1.0
    allow_fly_over: bool = True

    def __post_init__(self) -> None:
        for name in (
            "cruise_altitude_m",
            "max_altitude_m",
            "safety_distance_m",
            "sample_step_m",
            "time_budget_s",
        ):
            _finite(name, getattr(self, name))
        _require(self.cruise_altitude_m > 0, "cruise_altitude_m must be > 0")
        _require(
            self.max_altitude_m >= self.cruise_altitude_m,
            "max_altitude_m must be >= cruise_altitude_m",
        )
        _require(self.safety_distance_m > 0, "safety_distance_m must be > 0")
        _require(0 < self.sample_step_m <= 2.0, "sample_step_m must be within (0, 2]")
        _require(self.time_budget_s > 0, "time_budget_s must be > 0")


@dataclass(frozen=True)
class Configuration:
    """A pose of the aircraft: position (m), heading (rad from +x, counter-clockwise) and
    flight-path angle (rad, positive climbing)."""

    x: float
    y: float
    z: float
    heading_rad: float = 0.0
    pitch_rad: float = 0.0


class FailureReason(enum.StrEnum):
    """Why a leg could not be planned. Stable names: the service maps them to error codes."""

    START_IN_SAFETY_ZONE = "start_in_safety_zone"
    GOAL_IN_SAFETY_ZONE = "goal_in_safety_zone"
    BLOCKED = "blocked"
    """No way round or over the buildings en route (or none the vehicle can fly)."""
    NO_ROOM_TO_CLIMB_OUT = "no_room_to_climb_out"
    """A fixed-wing vehicle finds no straight climb-out from the start and no clear helix over
    it: the pad is too close to the buildings beside it."""
    NO_ROOM_TO_GLIDE_IN = "no_room_to_glide_in"
    """Likewise at the goal: no straight glide-in and no clear helix over it."""
    ABOVE_MAX_ALTITUDE = "above_max_altitude"
    BUDGET_EXHAUSTED = "budget_exhausted"


class Strategy(enum.StrEnum):
    """How the waypoint search orders its candidates."""

    ENERGY = "energy"
    """Best first on energy spent plus the energy of the straight way on (the default)."""
    PAPER = "paper"
    """Depth first, candidates ordered by the seed paper's rules 1-4 and Algorithm 3."""


class DecisionAction(enum.StrEnum):
    """What the planner did about a building (or that it flew straight)."""

    DIRECT = "direct"
    FLY_AROUND = "fly_around"
    FLY_OVER = "fly_over"
    FLY_OVER_REFUSED = "fly_over_refused"
    """A fly-over that would have reached the ceiling, so was not tried."""


@dataclass(frozen=True)
class Decision:
    """One step of the planner's reasoning, kept for the caller: which building was flown
    around or over (or why a candidate was refused)."""

    action: DecisionAction
    building_id: str | None
    reason: str


@dataclass(frozen=True)
class ClearanceReport:
    """What the independent verifier measured on a sampled path."""

    min_clearance_m: float
    nearest_building_id: str | None
    max_horizontal_curvature_per_m: float
    max_vertical_curvature_per_m: float
    min_pitch_deg: float
    max_pitch_deg: float
    min_altitude_m: float
    max_altitude_m: float


@dataclass(frozen=True)
class LegResult:
    """A planned, verified leg.

    `samples` is an (N, 3) array of x, y, z positions at most `sample_step_m` apart along the
    path, starting at the start and ending at the goal.
    """

    waypoints: tuple[Configuration, ...]
    samples: FloatArray = field(repr=False)
    length_m: float
    energy_wh: float
    duration_s: float
    decisions: tuple[Decision, ...]
    report: ClearanceReport


@dataclass(frozen=True)
class LegFailure:
    """A leg that cannot be planned, with the reason and the building involved."""

    reason: FailureReason
    message: str
    building_id: str | None = None
    decisions: tuple[Decision, ...] = ()


class UnsafePathError(AssertionError):
    """Raised when a path about to leave the core fails independent verification: a bug."""


class PlanningTimeoutError(Exception):
    """The planning time budget ran out before a complete answer was found. Never a partial
    result: callers get this instead."""
