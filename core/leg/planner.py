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
from dataclasses import dataclass, replace

import numpy as np

from core.airspace.obstacles import EnvelopeLayer, ObstacleIndex
from core.dubins import dubins_path_3d
from core.energy import energy_rates, path_energy_wh, path_length_m
from core.leg.search import (
    SLOPE_USE,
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
    FloatArray,
    LegFailure,
    LegResult,
    PlanningParams,
    UnsafePathError,
    Vehicle,
)
from core.verify import verify_path, violations

VERIFY_SLACK_M = 0.2
"""Extra distance a start or goal must keep beyond r, so that the verifier's conservative
bound (it densifies the path and subtracts half its spacing) still passes next to it."""
PITCH_HEADROOM = 0.98
VERTICAL_RADIUS_HEADROOM = 1.03
SAMPLES_PER_RADIUS = 0.25
"""Flyable paths use 98 % of the pitch limits and 103 % of the vertical radius, sampled at most
a quarter of the smaller turning radius apart: the polyline's chords then stay within the
vehicle's limits as the verifier measures them."""
HELIX_HEADINGS = (0.0, math.pi / 2, math.pi, -math.pi / 2)
SEARCH_EXPANSIONS = 1500
FALLBACK_SHARE = 0.4
"""Share of the remaining budget each altitude of the visibility-graph fallback may use."""


@dataclass(frozen=True)
class _Attempt:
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


VERTICAL_ATTEMPTS = tuple(_Attempt("vertical", "vertical", f) for f in (0.3, 0.8, 1.6))
FIXED_WING_ATTEMPTS = (
    _Attempt("climb", "glide", 0.3, expansions=250),
    _Attempt("climb", "glide", 0.3, order="paper", expansions=250),
    _Attempt("climb", "helix", 0.3, expansions=250),
    _Attempt("helix", "glide", 0.3, expansions=250),
    _Attempt("helix", "helix", 0.3),
    _Attempt("climb", "glide", 0.8, expansions=250),
    _Attempt("helix", "helix", 0.8),
    _Attempt("helix", "helix", 1.6),
)
"""A fixed-wing vehicle first tries to climb out and glide in on straight slopes (shortest,
where there is room); then a helix at whichever end has no room for a slope; then helices at
both. Glides get few expansions: one that does not fit shows quickly."""


def _hard_margin(params: PlanningParams) -> float:
    """How far outside an envelope every sample must stay: covers the chord between samples."""
    return 0.5 + 0.25 * params.sample_step_m


def _failure(
    reason: FailureReason,
    message: str,
    obstacles: ObstacleIndex,
    building: int | None,
    decisions: tuple[Decision, ...] = (),
) -> LegFailure:
    building_id = obstacles.buildings[building].id if building is not None else None
    return LegFailure(reason, message, building_id, decisions)


def _vertical(x: float, y: float, z0: float, z1: float, step: float) -> FloatArray:
    n = max(1, math.ceil(abs(z1 - z0) / step))
    z = np.linspace(z0, z1, n + 1)
    return np.column_stack([np.full(n + 1, x), np.full(n + 1, y), z])


def _configurations(points: Sequence[Point3], vehicle: Vehicle) -> list[Configuration]:
    """Poses at the waypoints: heading and pitch of the incoming direction at the end, of the
    outgoing one at the start, and of the bisector in between (eqs. 7-9 on unit vectors)."""
    poses = []
    climb = PITCH_HEADROOM * vehicle.max_climb_rad
    descent = PITCH_HEADROOM * vehicle.max_descent_rad
    count = len(points)
    headings = [
        math.atan2(b[1] - a[1], b[0] - a[0])
        for a, b in itertools.pairwise(points)
        if math.hypot(b[0] - a[0], b[1] - a[1]) > 1e-9
    ]
    for i, p in enumerate(points):
        vectors = []
        if i > 0:
            vectors.append(np.subtract(p, points[i - 1]))
        if i < count - 1:
            vectors.append(np.subtract(points[i + 1], p))
        units = [v / np.linalg.norm(v) for v in vectors if np.linalg.norm(v) > 1e-9]
        direction = np.sum(units, axis=0) if units else np.array([1.0, 0.0, 0.0])
        # Next to a level segment the pose is level too: the climb or descent then rounds off
        # before the level part instead of overshooting it (a fly-over would rise above its
        # height, possibly past the ceiling).
        if any(abs(v[2]) < 1e-9 * max(1.0, float(np.linalg.norm(v))) for v in vectors):
            direction = np.array([direction[0], direction[1], 0.0])
        horizontal = math.hypot(direction[0], direction[1])
        if horizontal > 1e-9:
            heading = math.atan2(direction[1], direction[0])
        else:
            # A vertical step (a fixed-wing helix climb or descent): face the way it goes on.
            heading = headings[0] if i == 0 or not headings else headings[-1]
        pitch = math.atan2(direction[2], horizontal)
        poses.append(Configuration(p[0], p[1], p[2], heading, min(max(pitch, -descent), climb)))
    return poses


def flyable_samples(
    points: Sequence[Point3],
    vehicle: Vehicle,
    step: float,
    *,
    start_turn: float = 0.0,
    end_turn: float = 0.0,
) -> tuple[FloatArray, tuple[Configuration, ...]] | None:
    """Samples (at most `step` apart) of the 3D Dubins path through distinct waypoints, and
    the poses used at them; None where a Dubins path is missing. `start_turn` and `end_turn`
    turn the heading at the first and last pose (radians), for helices over an end point.
    Shared with the benchmark's baselines, so that every planner is made flyable the same
    way."""
    poses = _configurations(points, vehicle)
    if start_turn:
        poses[0] = replace(poses[0], heading_rad=poses[0].heading_rad + start_turn)
    if end_turn:
        poses[-1] = replace(poses[-1], heading_rad=poses[-1].heading_rad + end_turn)
    # What the client flies is the polyline through the samples, and a chord across a turn
    # reads steeper and bends harder in pitch than the arc it cuts: sample finely against the
    # radii and keep a little headroom on the limits, so the polyline itself stays within them.
    step = min(
        step, SAMPLES_PER_RADIUS * min(vehicle.min_turn_radius_m, vehicle.min_vertical_radius_m)
    )
    chunks = []
    for a, b in itertools.pairwise(poses):
        path = dubins_path_3d(
            a,
            b,
            vehicle.min_turn_radius_m,
            VERTICAL_RADIUS_HEADROOM * vehicle.min_vertical_radius_m,
            PITCH_HEADROOM * vehicle.max_climb_rad,
            PITCH_HEADROOM * vehicle.max_descent_rad,
        )
        if path is None:
            return None
        chunks.append(path.sample(step)[:-1])
    chunks.append(np.asarray([[poses[-1].x, poses[-1].y, poses[-1].z]]))
    return np.vstack(chunks), tuple(poses)


def _dedupe(points: Sequence[Point3]) -> list[Point3]:
    kept = [points[0]]
    for p in points[1:]:
        if math.dist(p, kept[-1]) > 1e-6:
            kept.append(p)
    return kept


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
        return _finish(
            samples,
            (Configuration(*s), Configuration(*g)),
            (Decision("direct", None, "the start and the goal coincide"),),
            obstacles,
            vehicle,
            params,
            payload_kg,
        )
    layer = obstacles.layer(r)
    hard = _hard_margin(params)
    cruise = params.cruise_altitude_m
    last: LegFailure | None = None
    attempts = VERTICAL_ATTEMPTS if vehicle.vertical_takeoff else FIXED_WING_ATTEMPTS
    slopes = {"climb": True, "glide": True}
    if not vehicle.vertical_takeoff:
        # Searching for a climb-out or a glide-in where no straight slope fits in any
        # direction only wastes the budget: look first.
        margin = hard + 0.3 * vehicle.min_turn_radius_m
        slopes["climb"] = _slope_fits(layer, s, cruise, vehicle, margin, hard + 1.0, climbing=True)
        slopes["glide"] = _slope_fits(layer, g, cruise, vehicle, margin, hard + 1.0, climbing=False)
    for attempt in attempts:
        if attempt.order == strategy:
            continue  # the same search as an earlier attempt
        if not slopes.get(attempt.start, True) or not slopes.get(attempt.end, True):
            continue
        grow = hard + attempt.factor * vehicle.min_turn_radius_m
        node_start: Point3 = (
            (s[0], s[1], s[2]) if attempt.start == "climb" else (s[0], s[1], max(s[2], cruise))
        )
        search_goal = SearchGoal(g[0], g[1], g[2], column=attempt.column_goal)
        exempt = frozenset(
            layer.containing((s[0], s[1], 0.0), grow, hard)
            + layer.containing((g[0], g[1], 0.0), grow, hard)
        )
        settings = SearchSettings(
            vehicle=vehicle,
            payload_kg=payload_kg,
            cruise_altitude_m=cruise,
            max_altitude_m=params.max_altitude_m,
            grow_m=grow,
            hard_grow_m=hard,
            top_margin_m=hard + 1.0,
            allow_fly_over=params.allow_fly_over,
            strategy=attempt.order or strategy,
            deadline=deadline,
            max_expansions=attempt.expansions or SEARCH_EXPANSIONS,
        )
        found = LegSearch(
            layer,
            obstacles.building_ids,
            node_start,
            search_goal,
            settings,
            exempt=exempt,
            climb_over_start=attempt.over_start,
        ).run()
        if (
            isinstance(found, SearchFailure)
            and found.reason is FailureReason.BLOCKED
            and attempt.over_start
            and attempt.column_goal
        ):
            found = (
                _level_fallback(
                    layer, node_start, g, settings, exempt, climb_anywhere_over_start=True
                )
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
        flown = _dedupe(points)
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
                else (np.asarray([flown[0]]), tuple(_configurations(flown, vehicle)))
            )
            if candidate is not None and not _touches(layer, candidate[0], hard, exempt):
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
            up = _vertical(s[0], s[1], s[2], node_start[2], params.sample_step_m)
            down = _vertical(g[0], g[1], samples[-1, 2], g[2], params.sample_step_m)
            samples = np.vstack([up[:-1], samples, down[1:]])
        return _finish(samples, poses, found.decisions, obstacles, vehicle, params, payload_kg)
    assert last is not None
    return last


def _level_fallback(
    layer: EnvelopeLayer,
    start: Point3,
    goal: Sequence[float],
    settings: SearchSettings,
    exempt: frozenset[int],
    climb_anywhere_over_start: bool,
) -> SearchResult | None:
    """The shortest level way round on the visibility graph of the envelopes, for when the
    tangent-guided search boxes itself in: at the start's altitude, and, for a vehicle that
    can climb over its start, also just under the ceiling, where few buildings still stand in
    the way. The cheaper of the two in energy (the climb included) wins."""
    rates = energy_rates(settings.vehicle, settings.payload_kg)
    altitudes = [start[2]]
    if climb_anywhere_over_start:
        high = settings.max_altitude_m - 1.0
        if high > start[2] + 1.0:
            altitudes.insert(0, high)
    best: tuple[float, tuple[Point3, ...], float] | None = None
    for altitude in altitudes:
        # Each altitude gets a share of what is left: a level that is walled in can take
        # long to prove so, and must not starve the other.
        now = time.perf_counter()
        share = min(settings.deadline, now + FALLBACK_SHARE * (settings.deadline - now))
        path = shortest_level_path(
            layer,
            (start[0], start[1]),
            (goal[0], goal[1]),
            altitude,
            settings.grow_m,
            settings.hard_grow_m,
            settings.top_margin_m,
            TANGENT_CLEARANCE_M,
            exempt,
            share,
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


SLOPE_DIRECTIONS = 16


def _slope_fits(
    layer: EnvelopeLayer,
    point: Sequence[float],
    cruise_m: float,
    vehicle: Vehicle,
    grow_m: float,
    top_margin_m: float,
    *,
    climbing: bool,
) -> bool:
    """Whether a straight climb from `point` to cruise altitude (or a glide down to it) fits
    in at least one of a few directions without entering a grown envelope."""
    rise = cruise_m - float(point[2])
    if rise <= 1e-6:
        return True
    limit = vehicle.max_climb_rad if climbing else vehicle.max_descent_rad
    slope = math.tan(SLOPE_USE * limit)
    run = rise / slope + 2.0 * vehicle.min_vertical_radius_m * math.tan(0.5 * limit)
    for k in range(SLOPE_DIRECTIONS):
        angle = 2.0 * math.pi * k / SLOPE_DIRECTIONS
        far = (point[0] + run * math.cos(angle), point[1] + run * math.sin(angle), cruise_m)
        if layer.first_segment_conflict(point, far, grow_m, top_margin_m) is None:
            return True
    return False


def _touches(
    layer: EnvelopeLayer, samples: FloatArray, hard: float, exempt: frozenset[int]
) -> bool:
    if layer.first_point_conflict(samples, hard, hard, skip=exempt) is not None:
        return True
    return bool(exempt) and layer.exact_samples_conflict(samples, exempt, hard) is not None


def _finish(
    samples: FloatArray,
    poses: tuple[Configuration, ...],
    decisions: tuple[Decision, ...],
    obstacles: ObstacleIndex,
    vehicle: Vehicle,
    params: PlanningParams,
    payload_kg: float,
) -> LegResult:
    report = verify_path(samples, obstacles.prisms, vertical_ends=vehicle.vertical_takeoff)
    broken = violations(report, vehicle, params)
    if broken:
        raise UnsafePathError("planned path failed verification: " + "; ".join(broken))
    length = path_length_m(samples)
    if not decisions:
        decisions = (Decision("direct", None, "the straight path is clear"),)
    return LegResult(
        waypoints=poses,
        samples=samples,
        length_m=length,
        energy_wh=path_energy_wh(samples, vehicle, payload_kg),
        duration_s=length / vehicle.cruise_speed_mps,
        decisions=decisions,
        report=report,
    )
