"""Planners built on the project's own envelope machinery: ours, the paper's 3DE-PP, 3D-TG and
the reference.

- `ours`: `plan_leg` with the energy-first waypoint search (the service's planner).
- `paper`: `plan_leg` with the paper's depth-first waypoint selection (Algorithm 3).
- `tg3d`: tangent and target guidance, fly-around only (the paper's ref. 32): `plan_leg` with
  strategy "paper" and fly-over switched off. Tangent guidance *is* the fly-around half of
  3DE-PP (tangent points to the conflicting envelope, steered towards the target), so this
  reuses it rather than writing a second, weaker copy.
- `reference`: spends whatever it takes for a best-known energy: the shortest level path on the
  visibility graph of the envelopes at every altitude from cruise to the ceiling in 5 m steps
  and at several search margins, each made flyable and checked, plus ours; the lowest energy
  that passes the verifier wins.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from bench.baselines.common import air_ends, finish, judge, search_checker
from core.airspace.checker import OVER_TOP_M, AirspaceChecker, Margins, hard_margin_m
from core.airspace.obstacles import ObstacleIndex
from core.energy import path_energy_wh
from core.leg.planner import plan_leg
from core.leg.visibility import shortest_level_path
from core.model import FloatArray, LegResult, PlanningParams, Strategy, Vehicle

REFERENCE_STEP_M = 5.0
REFERENCE_MARGINS = (0.3, 0.8, 1.6)
"""Search margins in horizontal turning radii, as in the leg planner's schedule."""


def _leg(
    start: Sequence[float],
    goal: Sequence[float],
    index: ObstacleIndex,
    vehicle: Vehicle,
    params: PlanningParams,
    budget_s: float,
    strategy: Strategy,
) -> FloatArray | None:
    result = plan_leg(
        start, goal, index, vehicle, replace(params, time_budget_s=budget_s), 0.0, strategy=strategy
    )
    return result.samples if isinstance(result, LegResult) else None


def ours(
    start: Sequence[float],
    goal: Sequence[float],
    index: ObstacleIndex,
    vehicle: Vehicle,
    params: PlanningParams,
    budget_s: float,
) -> FloatArray | None:
    """The project's planner (3DE-PP improved, energy-first search)."""
    return _leg(start, goal, index, vehicle, params, budget_s, Strategy.ENERGY)


def paper(
    start: Sequence[float],
    goal: Sequence[float],
    index: ObstacleIndex,
    vehicle: Vehicle,
    params: PlanningParams,
    budget_s: float,
) -> FloatArray | None:
    """3DE-PP as the paper selects waypoints (depth-first, Algorithm 3)."""
    return _leg(start, goal, index, vehicle, params, budget_s, Strategy.PAPER)


def tg3d(
    start: Sequence[float],
    goal: Sequence[float],
    index: ObstacleIndex,
    vehicle: Vehicle,
    params: PlanningParams,
    budget_s: float,
) -> FloatArray | None:
    """3D tangent/target guidance: fly around only (see the module docstring)."""
    return _leg(
        start, goal, index, vehicle, replace(params, allow_fly_over=False), budget_s, Strategy.PAPER
    )


def _level_candidates(
    start: Sequence[float],
    goal: Sequence[float],
    index: ObstacleIndex,
    vehicle: Vehicle,
    params: PlanningParams,
    deadline: float,
) -> list[FloatArray]:
    """Flyable, envelope-clear level paths at each altitude and margin."""
    layer = index.layer(params.safety_distance_m)
    hard = hard_margin_m(params.sample_step_m)
    top = hard + OVER_TOP_M
    found: list[FloatArray] = []
    altitudes = np.arange(params.cruise_altitude_m, params.max_altitude_m + 1e-9, REFERENCE_STEP_M)
    for altitude in altitudes.tolist():
        for factor in REFERENCE_MARGINS:
            if time.perf_counter() > deadline:
                return found
            grow = hard + factor * vehicle.min_turn_radius_m
            a, b = air_ends(start, goal, altitude, vehicle, search_checker(layer, params, grow))
            level_checker = AirspaceChecker(layer, Margins(grow, hard, top), params.max_altitude_m)
            path = shortest_level_path(
                level_checker, (a[0], a[1]), (b[0], b[1]), altitude, 1.0, deadline
            )
            if path is None:
                continue
            level = [(x, y, altitude) for x, y in path]
            samples = finish(start, goal, level, layer, vehicle, params, (grow,))
            if samples is not None:
                found.append(samples)
                break  # a wider margin at the same altitude is only longer
    return found


def reference(
    start: Sequence[float],
    goal: Sequence[float],
    index: ObstacleIndex,
    vehicle: Vehicle,
    params: PlanningParams,
    budget_s: float,
) -> FloatArray | None:
    """Best verified energy among the level visibility-graph paths and ours."""
    deadline = time.perf_counter() + budget_s
    candidates = _level_candidates(start, goal, index, vehicle, params, deadline)
    for strategy in Strategy:
        own = _leg(start, goal, index, vehicle, params, max(1.0, budget_s / 10), strategy)
        if own is not None:
            candidates.append(own)
    best, best_wh = None, math.inf
    for samples in sorted(candidates, key=lambda s: path_energy_wh(s, vehicle, 0.0)):
        if not judge(samples, index, vehicle, params):
            best, best_wh = samples, path_energy_wh(samples, vehicle, 0.0)
            break
    return best if math.isfinite(best_wh) else None
