"""The ways of flying a leg that the planner tries, in order: how each end is flown, and with
which search margin.

A vertical take-off vehicle climbs straight up over its start and descends straight down over
its goal, and tries wider and wider search margins (room for the Dubins turns to round a
corner). A fixed-wing vehicle climbs out and glides in on straight slopes within its pitch
limit where there is room, in a helix over the end point where there is not. Each `Attempt` is
one waypoint search (with the visibility-graph fallback), one smoothing into a flyable 3D
Dubins path and one check of it against the envelopes; the planner takes the first that gives
a verified path.
"""

from __future__ import annotations

import enum
import math
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from core.airspace.checker import AirspaceChecker, KeepOut, Margins
from core.airspace.obstacles import EnvelopeLayer, ObstacleIndex
from core.leg.ends import EndRoom
from core.leg.flyable import configurations, dedupe, finish, flyable_samples, vertical_samples
from core.leg.limits import PathTooLongError, max_length_m
from core.leg.search import (
    LegSearch,
    Point3,
    SearchFailure,
    SearchGoal,
    SearchResult,
    SearchSettings,
)
from core.leg.visibility import Detour, level_detour
from core.model import (
    Configuration,
    Decision,
    FailureReason,
    FloatArray,
    KeepOutVolume,
    LegFailure,
    LegResult,
    PlanningParams,
    Strategy,
    Vehicle,
    check_deadline,
)


class TakeOff(enum.StrEnum):
    """How the vehicle leaves its start."""

    VERTICAL = "vertical"
    """Straight up over the start (a vertical take-off vehicle)."""
    CLIMB = "climb"
    """A straight climb-out within the pitch limit."""
    HELIX = "helix"
    """Climbing turns over the start, where no straight climb-out fits."""


class Landing(enum.StrEnum):
    """How the vehicle reaches its goal."""

    VERTICAL = "vertical"
    """Straight down over the goal (a vertical take-off vehicle)."""
    GLIDE = "glide"
    """A straight glide within the descent limit."""
    HELIX = "helix"
    """Descending turns over the goal, where no straight glide fits."""


HELIX_HEADINGS = (0.0, math.pi / 2, math.pi, -math.pi / 2)
"""Turns (rad) of the heading a helix over an end leaves or arrives in: where the first one
touches a building beside the end, the others are tried."""
SEARCH_EXPANSIONS = 1500
"""Expansions of one waypoint search, unless its attempt says fewer."""
INCUMBENT_AFTER = 150
"""Expansions after which a waypoint search that has not finished gets the visibility-graph
detour as its incumbent (most legs finish well before; the slow ones in dense cities are
the ones that need the detour, or that it bounds)."""
INCUMBENT_EXTRA = 150
"""Expansions a search with an incumbent may still make to beat it."""


@dataclass(frozen=True)
class LegRequest:
    """What `plan_leg` was asked, already checked, with its deadline: what every attempt
    flies."""

    start: Point3
    goal: Point3
    obstacles: ObstacleIndex
    vehicle: Vehicle
    params: PlanningParams
    payload_kg: float
    strategy: Strategy
    deadline: float
    """time.monotonic() at which the budget runs out."""
    keep_out: tuple[KeepOut, ...] = ()
    """Airspace to keep out of besides the buildings (every checker of the leg holds it)."""
    volumes: tuple[KeepOutVolume, ...] = ()
    """Restriction volumes active while the leg is flown: both verifiers judge the path
    against them."""

    @property
    def layer(self) -> EnvelopeLayer:
        return self.obstacles.layer(self.params.safety_distance_m)

    def failure(
        self,
        reason: FailureReason,
        message: str,
        building: int | None = None,
        decisions: tuple[Decision, ...] = (),
    ) -> LegFailure:
        """A failure naming the building (by its index) involved, if any."""
        building_id = self.obstacles.building_ids[building] if building is not None else None
        return LegFailure(reason, message, building_id, decisions)

    def out_of_time(self) -> LegFailure:
        return self.failure(FailureReason.BUDGET_EXHAUSTED, "the planning time budget ran out")

    @property
    def max_length_m(self) -> float:
        """The longest path this leg may have (`core.leg.limits`)."""
        return max_length_m(self.start, self.goal, self.vehicle, self.params)

    def too_long(
        self, length_m: float, max_length_m: float, decisions: tuple[Decision, ...] = ()
    ) -> LegFailure:
        """The `path_too_long` failure of a path of `length_m`, with both figures."""
        error = PathTooLongError(length_m, max_length_m)
        return LegFailure(
            FailureReason.PATH_TOO_LONG,
            str(error),
            None,
            decisions,
            length_m=error.length_m,
            max_length_m=error.max_length_m,
        )


@dataclass(frozen=True)
class Attempt:
    """One way of flying the leg: its take-off and landing, and the search margin beyond the
    hard margin (`margin_radii`, in horizontal turning radii). `order` overrides the leg's
    search strategy (depth first commits to a way through quickly, where best-first search
    would exhaust a small `expansions`)."""

    take_off: TakeOff
    landing: Landing
    margin_radii: float
    order: Strategy | None = None
    expansions: int = SEARCH_EXPANSIONS

    @property
    def column_goal(self) -> bool:
        """Whether the search may end anywhere over the goal (the descent comes after)."""
        return self.landing is not Landing.GLIDE

    @property
    def over_start(self) -> bool:
        """Whether the vehicle can gain height over its start point without moving on."""
        return self.take_off is not TakeOff.CLIMB

    @property
    def has_helix(self) -> bool:
        return self.take_off is TakeOff.HELIX or self.landing is Landing.HELIX

    def fly(self, leg: LegRequest, room: EndRoom) -> LegResult | LegFailure:
        """Search, smooth and check this way of flying the leg: a verified leg, or why not."""
        margins = Margins.for_search(
            leg.params.sample_step_m, self.margin_radii * leg.vehicle.min_turn_radius_m
        )
        checker = AirspaceChecker.for_leg(
            leg.layer, margins, leg.params.max_altitude_m, leg.start, leg.goal, leg.keep_out
        )
        found = self._search(leg, checker)
        if isinstance(found, SearchFailure):
            index = found.building_index
            building = int(checker.layer.owner[index]) if index is not None else None
            return leg.failure(found.reason, found.message, building, found.decisions)
        flown, top_of_climb_m = self._waypoints(leg, found.points)
        # A vertical take-off and landing are flown besides the Dubins path.
        vertical_m = (
            (top_of_climb_m - leg.start[2]) + (flown[-1][2] - leg.goal[2])
            if self.take_off is TakeOff.VERTICAL
            else 0.0
        )
        try:
            smoothed = self._smooth(leg, checker, flown, room, leg.max_length_m - vertical_m)
        except PathTooLongError as error:
            return leg.too_long(error.length_m + vertical_m, leg.max_length_m, found.decisions)
        if smoothed is None:
            if time.monotonic() > leg.deadline:
                return leg.out_of_time()
            return leg.failure(
                FailureReason.BLOCKED,
                "the flyable path could not keep clear of the envelopes",
                None,
                found.decisions,
            )
        samples, poses = smoothed
        if self.take_off is TakeOff.VERTICAL:
            samples = _vertical_ends(leg, samples, top_of_climb_m)
        try:
            return finish(
                samples,
                poses,
                found.decisions,
                leg.obstacles,
                leg.vehicle,
                leg.params,
                leg.payload_kg,
                volumes=leg.volumes,
                deadline=leg.deadline,
            )
        except PathTooLongError as error:
            return leg.too_long(error.length_m, error.max_length_m, found.decisions)

    def _search(self, leg: LegRequest, checker: AirspaceChecker) -> SearchResult | SearchFailure:
        """The waypoint search from where this take-off starts it, and the visibility-graph
        detour where the vehicle can climb over its start: where the search takes long, the
        detour becomes its incumbent (the search goes on only while it can still beat it),
        and where the search boxes itself in, the detour is the answer."""
        s, g = leg.start, leg.goal
        cruise = leg.params.cruise_altitude_m
        start = s if self.take_off is TakeOff.CLIMB else (s[0], s[1], max(s[2], cruise))
        detours: list[Detour | None] = []

        def detour() -> Detour | None:
            if not detours:
                detours.append(
                    level_detour(checker, start, g, leg.vehicle, leg.payload_kg, leg.deadline)
                )
            return detours[0]

        def incumbent() -> float:
            found = detour()
            return math.inf if found is None else found.energy_wh

        with_detour = self.over_start and self.column_goal
        settings = SearchSettings(
            vehicle=leg.vehicle,
            payload_kg=leg.payload_kg,
            cruise_altitude_m=cruise,
            allow_fly_over=leg.params.allow_fly_over,
            strategy=self.order or leg.strategy,
            deadline=leg.deadline,
            max_expansions=self.expansions,
            incumbent=incumbent if with_detour else None,
            incumbent_after=INCUMBENT_AFTER,
            incumbent_extra=INCUMBENT_EXTRA,
        )
        goal = SearchGoal(g[0], g[1], g[2], column=self.column_goal)
        found = LegSearch(
            checker,
            leg.obstacles.building_ids,
            start,
            goal,
            settings,
            climb_over_start=self.over_start,
        ).run()
        if isinstance(found, SearchFailure) and found.reason is FailureReason.BLOCKED:
            way = detour() if with_detour else None
            return way.result if way is not None else found
        return found

    def _waypoints(self, leg: LegRequest, found: Sequence[Point3]) -> tuple[list[Point3], float]:
        """The searched polyline with this attempt's ends put on (helices as vertical steps
        over the end points, which the Dubins fit turns into loops), and the altitude the
        vertical take-off climbs to."""
        s, g = leg.start, leg.goal
        points = list(found)
        if self.take_off is TakeOff.VERTICAL:
            # The search may have climbed straight up over the start (to fly over a building
            # beside it): that is part of the take-off.
            while len(points) > 1 and points[1][:2] == points[0][:2]:
                points.pop(0)
        top_of_climb_m = points[0][2]
        if self.column_goal:
            points.append((g[0], g[1], points[-1][2]))
        if self.take_off is TakeOff.HELIX:
            points.insert(0, s)
        if self.landing is Landing.HELIX:
            points.append(g)
        return dedupe(points), top_of_climb_m

    def _smooth(
        self,
        leg: LegRequest,
        checker: AirspaceChecker,
        flown: list[Point3],
        room: EndRoom,
        max_length_m: float,
    ) -> tuple[FloatArray, tuple[Configuration, ...]] | None:
        """The flyable samples through the waypoints that the checker finds clear: a helix
        may turn either way and leave in any direction, so where the first one touches a
        building beside the start or goal, the others are tried (and `room` told where).
        Raises `PathTooLongError` for a path longer than `max_length_m`."""
        for turn in HELIX_HEADINGS if self.has_helix else (0.0,):
            candidate = self._flyable(leg, flown, turn, max_length_m)
            if candidate is None:
                continue
            if _clear(checker, candidate[0], leg.deadline):
                return candidate
            if self.has_helix:
                room.record_touching(
                    checker,
                    candidate[0],
                    leg.params.cruise_altitude_m,
                    helix_over_start=self.take_off is TakeOff.HELIX,
                    helix_over_goal=self.landing is Landing.HELIX,
                )
        return None

    def _flyable(
        self, leg: LegRequest, flown: list[Point3], turn: float, max_length_m: float
    ) -> tuple[FloatArray, tuple[Configuration, ...]] | None:
        if len(flown) == 1:
            return np.asarray([flown[0]]), tuple(configurations(flown, leg.vehicle))
        return flyable_samples(
            flown,
            leg.vehicle,
            leg.params.sample_step_m,
            start_turn=turn if self.take_off is TakeOff.HELIX else 0.0,
            end_turn=turn if self.landing is Landing.HELIX else 0.0,
            max_length_m=max_length_m,
            deadline=leg.deadline,
        )


CLEAR_BLOCK = 4096
"""Flown samples checked between two deadline checks (some tens of milliseconds)."""


def _clear(checker: AirspaceChecker, samples: FloatArray, deadline: float) -> bool:
    """`checker.samples_clear` block by block (each block shares its first sample with the
    previous one's last, so no step between two samples is left out), checking the deadline
    before each: a long path must not outlast the budget here either."""
    for first in range(0, max(len(samples) - 1, 1), CLEAR_BLOCK):
        check_deadline(deadline, "checking the flyable path")
        if not checker.samples_clear(samples[first : first + CLEAR_BLOCK + 1]):
            return False
    return True


def _vertical_ends(leg: LegRequest, samples: FloatArray, top_of_climb_m: float) -> FloatArray:
    """The samples with the vertical climb over the start and descent over the goal."""
    s, g, step = leg.start, leg.goal, leg.params.sample_step_m
    up = vertical_samples(s[0], s[1], s[2], top_of_climb_m, step)
    down = vertical_samples(g[0], g[1], float(samples[-1, 2]), g[2], step)
    return np.vstack([up[:-1], samples, down[1:]])


VERTICAL_ATTEMPTS = tuple(
    Attempt(TakeOff.VERTICAL, Landing.VERTICAL, radii) for radii in (0.3, 0.8, 1.6)
)
FIXED_WING_ATTEMPTS = (
    Attempt(TakeOff.CLIMB, Landing.GLIDE, 0.3, expansions=250),
    Attempt(TakeOff.CLIMB, Landing.GLIDE, 0.3, order=Strategy.PAPER, expansions=250),
    Attempt(TakeOff.CLIMB, Landing.HELIX, 0.3, expansions=250),
    Attempt(TakeOff.HELIX, Landing.GLIDE, 0.3, expansions=250),
    Attempt(TakeOff.HELIX, Landing.HELIX, 0.3),
    Attempt(TakeOff.CLIMB, Landing.GLIDE, 0.8, expansions=250),
    Attempt(TakeOff.HELIX, Landing.HELIX, 0.8),
    Attempt(TakeOff.HELIX, Landing.HELIX, 1.6),
)
"""A fixed-wing vehicle first tries to climb out and glide in on straight slopes (shortest,
where there is room); then a helix at whichever end has no room for a slope; then helices at
both. Glides get few expansions: one that does not fit shows quickly."""


def attempts_for(leg: LegRequest, room: EndRoom) -> Iterator[Attempt]:
    """The attempts worth making for this leg, in order: none that repeats an earlier search
    (its order is the leg's own strategy), none with a straight slope where none fits."""
    table = VERTICAL_ATTEMPTS if leg.vehicle.vertical_takeoff else FIXED_WING_ATTEMPTS
    for attempt in table:
        if attempt.order is leg.strategy:
            continue
        if attempt.take_off is TakeOff.CLIMB and not room.climb_slope:
            continue
        if attempt.landing is Landing.GLIDE and not room.glide_slope:
            continue
        yield attempt
