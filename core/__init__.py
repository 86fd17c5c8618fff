"""The planning core: pure computation on dataclasses and numpy arrays.

No web framework, database, settings or file I/O lives here (a test enforces it). Every planner
call takes an explicit time budget. This module is the public API: the service imports from
here only (a test enforces that too); the subpackages are the core's own business.

- One leg: `plan_leg(start, goal, obstacles, vehicle, params, payload_kg)` -> `LegResult` or
  `LegFailure` (`core.leg`).
- Many stops: `plan_deliveries(job, obstacles, vehicle, params, options)` -> `DeliveryPlan`
  (`core.routing`).
- The sky: `ObstacleIndex(buildings)`, built once per set of buildings; `AirspaceChecker`, the
  one rule of what is clear (`core.airspace`); `check_stop`, whether a point is usable as a stop.
- The independent check: `verify_path` and `violations` against the real prisms.
"""

from core.airspace.checker import AirspaceChecker, KeepOut, Margins, hard_margin_m, pull_taut
from core.airspace.envelope import Envelope, fit_envelope, fit_envelopes
from core.airspace.obstacles import EnvelopeLayer, ObstacleIndex
from core.airspace.stops import StopCheck, check_stop
from core.energy import path_energy_wh, path_length_m
from core.leg.planner import plan_leg
from core.model import (
    Building,
    ClearanceReport,
    Configuration,
    Decision,
    DecisionAction,
    FailureReason,
    FloatArray,
    LegFailure,
    LegResult,
    PlanningParams,
    PlanningTimeoutError,
    Strategy,
    UnsafePathError,
    Vehicle,
)
from core.routing import (
    DEFAULT_METHOD,
    METHODS,
    ChargingStation,
    Customer,
    DeliveryJob,
    DeliveryPlan,
    RoutingOptions,
    Stop,
    Trip,
    Unserved,
    plan_deliveries,
)
from core.verify import PrismSet, verify_path, violations

__all__ = [
    "DEFAULT_METHOD",
    "METHODS",
    "AirspaceChecker",
    "Building",
    "ChargingStation",
    "ClearanceReport",
    "Configuration",
    "Customer",
    "Decision",
    "DecisionAction",
    "DeliveryJob",
    "DeliveryPlan",
    "Envelope",
    "EnvelopeLayer",
    "FailureReason",
    "FloatArray",
    "KeepOut",
    "LegFailure",
    "LegResult",
    "Margins",
    "ObstacleIndex",
    "PlanningParams",
    "PlanningTimeoutError",
    "PrismSet",
    "RoutingOptions",
    "Stop",
    "StopCheck",
    "Strategy",
    "Trip",
    "UnsafePathError",
    "Unserved",
    "Vehicle",
    "check_stop",
    "fit_envelope",
    "fit_envelopes",
    "hard_margin_m",
    "path_energy_wh",
    "path_length_m",
    "plan_deliveries",
    "plan_leg",
    "pull_taut",
    "verify_path",
    "violations",
]
