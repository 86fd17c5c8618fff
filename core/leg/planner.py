"""Plan one leg: a safe, flyable 3D path between two points among buildings (3DE-PP, improved).

1. Refuse what cannot be planned: a start or goal inside a safety zone or above the ceiling.
2. Take-off: a vertical take-off vehicle climbs straight up to cruise altitude (and descends
   straight down at the goal); a fixed-wing one climbs within its pitch limit on the way.
3. Search waypoints on straight segments around the envelopes (`core.leg.search`).
4. Make the waypoint polyline flyable with 3D Dubins paths between consecutive waypoints, with
   headings and flight-path angles from eqs. 7-9 (taken, at interior waypoints, along the
   bisector of the incoming and outgoing directions so that the turns round the corner outside
   the obstacle rather than into it), sampled at the requested step, and check the samples
   against the envelopes again. Where the rounding still touches one, search again with a wider
   margin.
5. Verify the sampled path with the independent verifier against the real prisms; a path that
   fails it is a bug and raises `UnsafePathError`, it is never returned.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Sequence

import numpy as np

from core.airspace.checker import OVER_TOP_M, AirspaceChecker, Margins, hard_margin_m
from core.airspace.obstacles import ObstacleIndex
from core.energy import energy_rates
from core.leg.attempts import FIXED_WING_ATTEMPTS, VERTICAL_ATTEMPTS, slope_fits
from core.leg.flyable import configurations, dedupe, finish, flyable_samples, vertical_samples
from core.leg.search import (
    TANGENT_CLEARANCE_M,
    LegSearch,
    Point3,
    SearchFailure,
    SearchGoal,
    SearchResult,
    SearchSettings,
)
from core.leg.visibility import shortest_level_path
from core.model import (
    Configuration,
    Decision,
    FailureReason,
    LegFailure,
    LegResult,
    PlanningParams,
    Vehicle,
)

VERIFY_SLACK_M = 0.2
"""Extra distance a start or goal must keep beyond r, so that the verifier's conservative
bound (it densifies the path and subtracts half its spacing) still passes next to it."""
HELIX_HEADINGS = (0.0, math.pi / 2, math.pi, -math.pi / 2)
SEARCH_EXPANSIONS = 1500
FALLBACK_SHARE = 0.4
"""Share of the remaining budget each altitude of the visibility-graph fallback may use."""


def _failure(
    reason: FailureReason,
    message: str,
    obstacles: ObstacleIndex,
    building: int | None,
    decisions: tuple[Decision, ...] = (),
) -> LegFailure:
    building_id = obstacles.buildings[building].id if building is not None else None
    return LegFailure(reason, message, building_id, decisions)


def plan_leg(
    start: Sequence[float],
    goal: Sequence[float],
    obstacles: ObstacleIndex,
    vehicle: Vehicle,
    params: PlanningParams,
    payload_kg: float = 0.0,
    *,
    strategy: str = "energy",
) -> LegResult | LegFailure:
    """Plan a leg from `start` to `goal` ((x, y, z) local metres, z above the ground).

    `strategy` is "energy" (best first on energy, the default) or "paper" (the seed paper's
    depth-first waypoint selection). Returns a verified `LegResult`, or a `LegFailure` with the
    reason and the building involved; never a path that fails verification.
    """
    began = time.perf_counter()
    deadline = began + params.time_budget_s
    if strategy not in ("energy", "paper"):
        raise ValueError(f"unknown strategy {strategy!r}")
    if not 0.0 <= payload_kg <= vehicle.max_payload_kg:
        raise ValueError(f"payload_kg {payload_kg} outside [0, {vehicle.max_payload_kg}]")
    s = tuple(float(v) for v in start[:3])
    g = tuple(float(v) for v in goal[:3])
    if len(s) != 3 or len(g) != 3 or not all(math.isfinite(v) for v in s + g):
        raise ValueError("start and goal must be finite (x, y, z)")
    if s[2] < 0 or g[2] < 0:
        raise ValueError("heights are above the ground: z must be >= 0")
    r = params.safety_distance_m
    for point, reason, name in (
        (s, FailureReason.START_IN_SAFETY_ZONE, "start"),
        (g, FailureReason.GOAL_IN_SAFETY_ZONE, "goal"),
    ):
        if point[2] > params.max_altitude_m:
            return _failure(
                FailureReason.ABOVE_MAX_ALTITUDE,
                f"the {name} is above the ceiling of {params.max_altitude_m} m",
                obstacles,
                None,
            )
        clearance, nearest = obstacles.clearance(point, r + 1.0)
        if clearance < r + VERIFY_SLACK_M:
            return _failure(
                reason,
                f"the {name} is {clearance:.2f} m from a building, "
                f"inside the safety distance of {r} m",
                obstacles,
                nearest,
            )

    if math.dist(s, g) < 1e-6:
        samples = np.asarray([s, g], dtype=float)
        return finish(
            samples,
            (Configuration(*s), Configuration(*g)),
            (Decision("direct", None, "the start and the goal coincide"),),
            obstacles,
            vehicle,
            params,
            payload_kg,
        )
    layer = obstacles.layer(r)
    hard = hard_margin_m(params.sample_step_m)
    cruise = params.cruise_altitude_m
    last: LegFailure | None = None
    attempts = VERTICAL_ATTEMPTS if vehicle.vertical_takeoff else FIXED_WING_ATTEMPTS
    slopes = {"climb": True, "glide": True}
    if not vehicle.vertical_takeoff:
        # Searching for a climb-out or a glide-in where no straight slope fits in any
        # direction only wastes the budget: look first.
        margin = hard + 0.3 * vehicle.min_turn_radius_m
        sloped = AirspaceChecker(
            layer, Margins(margin, margin, hard + OVER_TOP_M), params.max_altitude_m
        )
        slopes["climb"] = slope_fits(sloped, s, cruise, vehicle, climbing=True)
        slopes["glide"] = slope_fits(sloped, g, cruise, vehicle, climbing=False)
    for attempt in attempts:
        if attempt.order == strategy:
            continue  # the same search as an earlier attempt
        if not slopes.get(attempt.start, True) or not slopes.get(attempt.end, True):
            continue
        margins = Margins.for_search(
            params.sample_step_m, attempt.factor * vehicle.min_turn_radius_m
        )
        checker = AirspaceChecker.for_leg(layer, margins, params.max_altitude_m, s, g)
        node_start: Point3 = (
            (s[0], s[1], s[2]) if attempt.start == "climb" else (s[0], s[1], max(s[2], cruise))
        )
        search_goal = SearchGoal(g[0], g[1], g[2], column=attempt.column_goal)
        settings = SearchSettings(
            vehicle=vehicle,
            payload_kg=payload_kg,
            cruise_altitude_m=cruise,
            allow_fly_over=params.allow_fly_over,
            strategy=attempt.order or strategy,
            deadline=deadline,
            max_expansions=attempt.expansions or SEARCH_EXPANSIONS,
        )
        found = LegSearch(
            checker,
            obstacles.building_ids,
            node_start,
            search_goal,
            settings,
            climb_over_start=attempt.over_start,
        ).run()
        if (
            isinstance(found, SearchFailure)
            and found.reason is FailureReason.BLOCKED
            and attempt.over_start
            and attempt.column_goal
        ):
            found = (
                _level_fallback(checker, node_start, g, settings, climb_anywhere_over_start=True)
                or found
            )
        if isinstance(found, SearchFailure):
            building = (
                int(layer.owner[found.building_index])
                if (found.building_index is not None)
                else None
            )
            failure = _failure(found.reason, found.message, obstacles, building, found.decisions)
            if found.reason is FailureReason.BUDGET_EXHAUSTED:
                return failure
            last = failure
            continue
        points = list(found.points)
        if attempt.start == "vertical":
            # The search may have climbed straight up over the start (to fly over a building
            # beside it): that is part of the take-off.
            while len(points) > 1 and points[1][:2] == points[0][:2]:
                points.pop(0)
            node_start = points[0]
        if attempt.column_goal:
            points.append((g[0], g[1], points[-1][2]))
        if attempt.start == "helix":
            points.insert(0, s)
        if attempt.end == "helix":
            points.append(g)
        flown = dedupe(points)
        smoothed = None
        # A helix may turn either way and leave in any direction: where the first one
        # touches a building beside the start or goal, the others are tried.
        turns = HELIX_HEADINGS if "helix" in (attempt.start, attempt.end) else (0.0,)
        for turn in turns:
            candidate = (
                flyable_samples(
                    flown,
                    vehicle,
                    params.sample_step_m,
                    start_turn=turn if attempt.start == "helix" else 0.0,
                    end_turn=turn if attempt.end == "helix" else 0.0,
                )
                if len(flown) > 1
                else (np.asarray([flown[0]]), tuple(configurations(flown, vehicle)))
            )
            if candidate is not None and checker.samples_clear(candidate[0]):
                smoothed = candidate
                break
        if smoothed is None:
            last = _failure(
                FailureReason.BLOCKED,
                "the flyable path could not keep clear of the envelopes",
                obstacles,
                None,
                found.decisions,
            )
            if time.perf_counter() > deadline:
                return _failure(
                    FailureReason.BUDGET_EXHAUSTED,
                    "the planning time budget ran out",
                    obstacles,
                    None,
                )
            continue
        samples, poses = smoothed
        if attempt.start == "vertical":
            up = vertical_samples(s[0], s[1], s[2], node_start[2], params.sample_step_m)
            down = vertical_samples(g[0], g[1], samples[-1, 2], g[2], params.sample_step_m)
            samples = np.vstack([up[:-1], samples, down[1:]])
        return finish(samples, poses, found.decisions, obstacles, vehicle, params, payload_kg)
    assert last is not None
    return last


def _level_fallback(
    checker: AirspaceChecker,
    start: Point3,
    goal: Sequence[float],
    settings: SearchSettings,
    climb_anywhere_over_start: bool,
) -> SearchResult | None:
    """The shortest level way round on the visibility graph of the envelopes, for when the
    tangent-guided search boxes itself in: at the start's altitude, and, for a vehicle that
    can climb over its start, also just under the ceiling, where few buildings still stand in
    the way. The cheaper of the two in energy (the climb included) wins."""
    rates = energy_rates(settings.vehicle, settings.payload_kg)
    altitudes = [start[2]]
    if climb_anywhere_over_start:
        high = checker.ceiling_m - 1.0
        if high > start[2] + 1.0:
            altitudes.insert(0, high)
    best: tuple[float, tuple[Point3, ...], float] | None = None
    for altitude in altitudes:
        # Each altitude gets a share of what is left: a level that is walled in can take
        # long to prove so, and must not starve the other.
        now = time.perf_counter()
        share = min(settings.deadline, now + FALLBACK_SHARE * (settings.deadline - now))
        path = shortest_level_path(
            checker, (start[0], start[1]), (goal[0], goal[1]), altitude, TANGENT_CLEARANCE_M, share
        )
        if path is None:
            continue
        points = tuple((x, y, altitude) for x, y in path)
        energy = (
            sum(
                rates.segment_wh(math.dist(a[:2], b[:2]), 0.0)
                for a, b in itertools.pairwise(points)
            )
            + rates.segment_wh(0.0, altitude - start[2])
            + rates.segment_wh(0.0, goal[2] - altitude)
        )
        if best is None or energy < best[0]:
            best = (energy, points, altitude)
    if best is None:
        return None
    _, points, altitude = best
    decision = Decision(
        "fly_around",
        None,
        f"shortest way round at {altitude:.1f} m on the "
        "visibility graph of the envelopes (the tangent search was boxed in)",
    )
    return SearchResult(points, (decision,))
