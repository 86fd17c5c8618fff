"""Plan one leg: a safe, flyable 3D path between two points among buildings (3DE-PP, improved).

1. Refuse what cannot be planned: a start or goal inside a safety zone or above the ceiling.
2. Try the ways of flying the leg in order (`core.leg.attempts`): how each end is flown
   (straight up and down for a vertical take-off vehicle; straight slopes within the pitch
   limit, or helices where there is no room, for a fixed-wing one) and with which search
   margin. Each attempt:
   a. searches waypoints on straight segments around the envelopes (`core.leg.search`), with
      the visibility-graph fallback where that search boxes itself in (`core.leg.visibility`);
   b. makes the waypoint polyline flyable with 3D Dubins paths (`core.leg.flyable`), with
      headings and flight-path angles from eqs. 7-9 (at interior waypoints along the bisector
      of the incoming and outgoing directions, so that the turns round the corner outside the
      obstacle rather than into it), sampled at the requested step, and checks the samples
      against the envelopes again; where the rounding still touches one, the next attempt
      searches with a wider margin.
3. Verify the sampled path with both independent checks (`core.verify`, shapely distances, and
   `core.verify_fcl`, FCL swept capsules) against the real prisms and the restriction volumes;
   a path that fails either is a bug and raises `UnsafePathError`, it is never returned.
4. Where every attempt failed, say why: blocked en route, or, for a fixed-wing vehicle, no room
   to climb out of the start or to glide in to the goal (`core.leg.ends`), so that an operator
   knows to move the pad.

Whether anything is clear is asked of one airspace checker per attempt
(`core.airspace.checker`); one deadline, from the caller's budget, bounds every step.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

import numpy as np

from core.airspace.checker import KeepOut
from core.airspace.obstacles import ObstacleIndex
from core.airspace.stops import check_stop
from core.leg.attempts import LegRequest, attempts_for
from core.leg.ends import EndRoom
from core.leg.flyable import finish
from core.model import (
    Configuration,
    Decision,
    DecisionAction,
    FailureReason,
    KeepOutVolume,
    LegFailure,
    LegResult,
    PlanningParams,
    PlanningTimeoutError,
    Strategy,
    Vehicle,
)


def plan_leg(
    start: Sequence[float],
    goal: Sequence[float],
    obstacles: ObstacleIndex,
    vehicle: Vehicle,
    params: PlanningParams,
    payload_kg: float = 0.0,
    *,
    strategy: Strategy = Strategy.ENERGY,
    keep_out: Sequence[KeepOut] = (),
    volumes: Sequence[KeepOutVolume] = (),
) -> LegResult | LegFailure:
    """Plan a leg from `start` to `goal` ((x, y, z) local metres, z above the ground) within
    `params.time_budget_s`.

    `strategy` orders the waypoint search (`Strategy.ENERGY`, best first on energy, or
    `Strategy.PAPER`, the seed paper's depth-first selection). Returns a verified `LegResult`,
    or a `LegFailure` with the reason and the building involved; never a path that fails
    verification, and never one longer than `core.leg.limits.max_length_m` (`path_too_long`,
    refused before it is sampled). Running out of the budget anywhere, inside sampling and
    verification included, is `budget_exhausted`. Raises ValueError for a request no city
    could satisfy (a payload over the vehicle's maximum, non-finite or underground points, an
    unknown strategy).

    `keep_out` is airspace to keep out of besides the buildings (`core.airspace.checker.
    KeepOut`: restriction volumes active while the leg is flown, the outside of the city's
    coverage); every attempt's checker holds it. `volumes` are the same restriction volumes in
    the planner-independent form (`KeepOutVolume`) that both independent checks (`core.verify`
    and `core.verify_fcl`) judge the returned path against, with the buildings.
    """
    leg = _request(start, goal, obstacles, vehicle, params, payload_kg, strategy, keep_out, volumes)
    refusal = _refusal(leg)
    if refusal is not None:
        return refusal
    if math.dist(leg.start, leg.goal) < 1e-6:
        return _coinciding(leg)
    room = EndRoom.survey(leg.layer, leg.start, leg.goal, vehicle, params, leg.keep_out)
    try:
        return _fly(leg, room)
    except PlanningTimeoutError:
        # Raised from inside sampling or verification, where the budget ran out mid-step.
        return leg.out_of_time()


def _fly(leg: LegRequest, room: EndRoom) -> LegResult | LegFailure:
    """The first attempt's verified leg, or why none gave one: a path too long where one was
    found (it says more than `blocked`), else the last attempt's failure, explained."""
    last: LegFailure | None = None
    too_long: LegFailure | None = None
    for attempt in attempts_for(leg, room):
        outcome = attempt.fly(leg, room)
        if isinstance(outcome, LegResult) or outcome.reason is FailureReason.BUDGET_EXHAUSTED:
            return outcome
        if time.monotonic() > leg.deadline:
            # A step cut short by the deadline (the visibility fallback gives up there) says
            # nothing about the city: never report `blocked` for want of time.
            return leg.out_of_time()
        if outcome.reason is FailureReason.PATH_TOO_LONG:
            too_long = too_long or outcome
        last = outcome
    assert last is not None, "every leg has at least one attempt"
    return too_long or room.explain(last, leg.obstacles.building_ids)


def _request(
    start: Sequence[float],
    goal: Sequence[float],
    obstacles: ObstacleIndex,
    vehicle: Vehicle,
    params: PlanningParams,
    payload_kg: float,
    strategy: Strategy | str,
    keep_out: Sequence[KeepOut],
    volumes: Sequence[KeepOutVolume] = (),
) -> LegRequest:
    """The checked request, with its deadline (the budget starts now)."""
    deadline = time.monotonic() + params.time_budget_s
    try:
        chosen = Strategy(strategy)
    except ValueError:
        raise ValueError(f"unknown strategy {strategy!r}") from None
    if not 0.0 <= payload_kg <= vehicle.max_payload_kg:
        raise ValueError(f"payload_kg {payload_kg} outside [0, {vehicle.max_payload_kg}]")
    s = tuple(float(v) for v in start[:3])
    g = tuple(float(v) for v in goal[:3])
    if len(s) != 3 or len(g) != 3 or not all(math.isfinite(v) for v in s + g):
        raise ValueError("start and goal must be finite (x, y, z)")
    if s[2] < 0 or g[2] < 0:
        raise ValueError("heights are above the ground: z must be >= 0")
    return LegRequest(
        (s[0], s[1], s[2]),
        (g[0], g[1], g[2]),
        obstacles,
        vehicle,
        params,
        payload_kg,
        chosen,
        deadline,
        tuple(keep_out),
        tuple(volumes),
    )


def _refusal(leg: LegRequest) -> LegFailure | None:
    """Why the leg cannot be planned at all: an end above the ceiling or too close to a
    building (the start is judged first)."""
    params = leg.params
    r = params.safety_distance_m
    for point, reason, name in (
        (leg.start, FailureReason.START_IN_SAFETY_ZONE, "start"),
        (leg.goal, FailureReason.GOAL_IN_SAFETY_ZONE, "goal"),
    ):
        if point[2] > params.max_altitude_m:
            return leg.failure(
                FailureReason.ABOVE_MAX_ALTITUDE,
                f"the {name} is above the ceiling of {params.max_altitude_m} m",
            )
        stop = check_stop(leg.obstacles, point, r)
        if not stop.usable:
            return LegFailure(
                reason,
                f"the {name} is {stop.clearance_m:.2f} m from a building, "
                f"inside the safety distance of {r} m",
                stop.building_id,
            )
    return None


def _coinciding(leg: LegRequest) -> LegResult:
    """The empty leg between a start and a goal that coincide."""
    s, g = leg.start, leg.goal
    return finish(
        np.asarray([s, g], dtype=float),
        (Configuration(*s), Configuration(*g)),
        (Decision(DecisionAction.DIRECT, None, "the start and the goal coincide"),),
        leg.obstacles,
        leg.vehicle,
        leg.params,
        leg.payload_kg,
        volumes=leg.volumes,
        deadline=leg.deadline,
    )
