"""The waypoint search of 3DE-PP (paper Algorithms 1-3), on straight segments between waypoints.

The paper's loop keeps a stack of pending targets (its C_a): fly straight towards the top one;
where the segment enters an envelope, push the fly-around or fly-over waypoints made for that
envelope and try again; where it is clear, commit the segment (its P_a). Every state of that
loop is (where we are, the pending stack), so the loop is a search over those states:

- `Strategy.PAPER` follows the paper: depth first, candidates ordered by rules 1-4 and
  Algorithm 3, backtracking to the next candidate only where one leads nowhere.
- `Strategy.ENERGY` (the default) is best first on energy spent plus the energy of the
  straight polyline through the pending targets, so it returns the cheapest of the candidate
  paths the paper's waypoints can make, not merely the first one found.

Segments are straight here; `core.leg.flyable` turns the waypoints into a flyable 3D Dubins path
and the attempt checks it again. Whether a segment or a waypoint is clear is the airspace
checker's rule (`core.airspace.checker`), with its search margin, so that the rounding of
corners by the Dubins turns stays outside the real envelope. Each edge changes height only
near one end (climbing just before a fly-over point, descending just before a lower target),
at a slope below the vehicle's limit, so that the Dubins path has room for its vertical arcs.
"""

from __future__ import annotations

import heapq
import itertools
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import shapely
import shapely.geometry.polygon

from core.airspace.checker import AirspaceChecker
from core.airspace.ellipse import Ellipse
from core.airspace.obstacles import SegmentConflict
from core.energy import energy_rates
from core.leg.waypoints import (
    ellipse_polygon,
    fly_around_points,
    line_crossing,
    polygon_fly_around,
)
from core.model import Decision, DecisionAction, FailureReason, Strategy, Vehicle

Point3 = tuple[float, float, float]

SLOPE_USE = 0.7
"""Fraction of the vehicle's climb and descent limits that straight segments may use: the rest
is left for the vertical arcs of the Dubins path."""
TANGENT_CLEARANCE_M = 0.5
"""Waypoints are made on ellipses this much larger than the ones conflicts are checked against,
so the new segments clear them by a margin instead of grazing them (a grazing segment is
judged by rounding, and the search then creeps along the boundary)."""
MAX_CLUSTER_ROUNDS = 6
"""How many times a cluster may grow by the neighbours its fly-around points fall into."""
MAX_PENDING = 16
"""Deepest pending stack: deeper means the search is circling, not progressing."""
KEEP_OUT_CANDIDATES = 2
"""Waypoints round a keep-out tried from one state (see `_keep_out_candidates`)."""


@dataclass(frozen=True)
class SearchSettings:
    """What the search needs to know about the vehicle, the flight and its limits (what is
    clear, with which margins and under which ceiling, is the checker's)."""

    vehicle: Vehicle
    payload_kg: float
    cruise_altitude_m: float
    allow_fly_over: bool
    strategy: Strategy
    deadline: float
    max_expansions: int = 4000
    incumbent: Callable[[], float] | None = None
    """Asked once, after `incumbent_after` expansions of a best-first search, for the energy
    (from the search's start, the landing included) of a path found another way (the
    visibility graph): from then on the search stops where nothing left can beat it, or
    after `incumbent_extra` more expansions (in a dense city a best-first search can go on
    for long below the bound, only to end a little cheaper, or not at all)."""
    incumbent_after: int = 0
    incumbent_extra: int = 0


@dataclass(frozen=True)
class SearchGoal:
    """Where the leg ends. A vertical-landing goal is a column: any altitude above (x, y)
    will do, the descent is added afterwards. Otherwise the goal is the point itself."""

    x: float
    y: float
    z: float
    column: bool


@dataclass
class _State:
    position: Point3
    pending: tuple[Point3 | None, ...]
    """Targets still to reach, the next first; None stands for the goal."""
    g: float
    parent: _State | None = None
    via: tuple[Point3, ...] = ()
    decisions: tuple[Decision, ...] = ()
    last_avoided: int | None = None
    f: float = field(default=0.0)


@dataclass(frozen=True)
class SearchResult:
    points: tuple[Point3, ...]
    """The polyline from the start node to the goal (for a column goal: above it)."""
    decisions: tuple[Decision, ...]


@dataclass(frozen=True)
class SearchFailure:
    reason: FailureReason
    message: str
    building_index: int | None
    decisions: tuple[Decision, ...] = ()


class _Allowance:
    """How long one search may go on: `max_expansions` expansions, and once the incumbent is
    known (best first only), only while the next state can still beat it, and for at most
    `incumbent_extra` more expansions."""

    def __init__(self, settings: SearchSettings, best_first: bool) -> None:
        self.s = settings
        self.best_first = best_first
        self.expansions = 0
        self.limit = settings.max_expansions
        self.bound = math.inf

    def spent(self, state: _State) -> bool:
        """Count the expansion of `state`; whether the search should stop instead."""
        self.expansions += 1
        incumbent = self.s.incumbent
        if self.best_first and incumbent and self.expansions == self.s.incumbent_after:
            self.bound = incumbent()
            if math.isfinite(self.bound):
                self.limit = min(self.limit, self.expansions + self.s.incumbent_extra)
        return self.expansions > self.limit or state.f >= self.bound


class LegSearch:
    """One search for one leg; create, then call `run()` once. `checker` decides what is clear
    (and holds the margins, the exemptions near the ends and the ceiling)."""

    def __init__(
        self,
        checker: AirspaceChecker,
        building_ids: Sequence[str],
        start: Point3,
        goal: SearchGoal,
        settings: SearchSettings,
        *,
        climb_over_start: bool,
    ) -> None:
        self.checker = checker
        self.margins = checker.margins
        # Envelope geometry, to make waypoints from; whether anything is clear is asked of
        # the checker only.
        self.layer = checker.layer
        self.building_ids = building_ids
        self.start = start
        self.goal = goal
        self.s = settings
        self.climb_over_start = climb_over_start
        vehicle = settings.vehicle
        self.rates = energy_rates(vehicle, settings.payload_kg)
        self.climb_slope = math.tan(SLOPE_USE * vehicle.max_climb_rad)
        self.descent_slope = math.tan(SLOPE_USE * vehicle.max_descent_rad)
        # Horizontal room the vertical arcs at both ends of a slope need.
        self.arc_room = (
            2.0
            * vehicle.min_vertical_radius_m
            * math.tan(0.5 * max(vehicle.max_climb_rad, vehicle.max_descent_rad))
        )
        self.conflict_counts: dict[int, int] = {}
        self.refusals: list[Decision] = []
        self._edge_cache: dict[tuple[Point3, Point3], SegmentConflict | None] = {}

    # -- geometry helpers --------------------------------------------------------------------
    def _resolve(self, target: Point3 | None, z: float) -> Point3:
        if target is not None:
            return target
        if self.goal.column:
            return (self.goal.x, self.goal.y, z)
        return (self.goal.x, self.goal.y, self.goal.z)

    def _edge(self, p: Point3, target: Point3) -> list[Point3] | None:
        """Points (after p) of the edge p -> target; None when it is too short to change height.

        The edge flies level at the highest of both ends and the cruise altitude. Below cruise
        altitude (a fixed-wing take-off) it climbs at once; otherwise it climbs just before a
        higher target (a fly-over point) and descends just before a lower one. Where that does
        not fit, a single straight slope within the limits is tried.
        """
        dx, dy = target[0] - p[0], target[1] - p[1]
        dh = math.hypot(dx, dy)
        if self.climb_over_start and target[2] > p[2] + 1e-6 and p[:2] == self.start[:2]:
            # Still over its start, a vehicle that climbs vertically (or in a helix) gains
            # the height where it is.
            return [(p[0], p[1], target[2]), target]
        level = max(p[2], target[2], self.s.cruise_altitude_m)
        rise, drop = level - p[2], level - target[2]
        # Each change of height gets a run long enough for its slope and its two vertical arcs.
        run_up = rise / self.climb_slope + self.arc_room if rise > 1e-6 else 0.0
        run_down = drop / self.descent_slope + self.arc_room if drop > 1e-6 else 0.0
        need = run_up + run_down
        if need <= dh and dh > 1e-9:
            ux, uy = dx / dh, dy / dh
            points: list[Point3] = []
            if run_up > 0:
                if p[2] < self.s.cruise_altitude_m - 1e-6:
                    points.append((p[0] + ux * run_up, p[1] + uy * run_up, level))
                else:
                    at = dh - run_up
                    points.append((p[0] + ux * at, p[1] + uy * at, p[2]))
            if run_down > 0:
                at = dh - run_down
                points.append((p[0] + ux * at, p[1] + uy * at, level))
            points.append(target)
            return points
        dz = target[2] - p[2]
        if abs(dz) < 1e-6:
            # Level below cruise altitude only where the vehicle already is (never a hop
            # along the ground in place of climbing out).
            return [target] if p[2] >= self.s.cruise_altitude_m - 1e-6 else None
        slope = self.climb_slope if dz > 0 else self.descent_slope
        if abs(dz) / slope + self.arc_room <= dh:
            return [target]
        return None

    def _energy(self, points: Sequence[Point3]) -> float:
        total = 0.0
        rates = self.rates
        for (x0, y0, z0), (x1, y1, z1) in itertools.pairwise(points):
            total += rates.segment_wh(math.hypot(x1 - x0, y1 - y0), z1 - z0)
        return total

    def _first_conflict(self, points: Sequence[Point3]) -> tuple[SegmentConflict, float] | None:
        """The first envelope the polyline enters (by the checker's segment rule), with the
        altitude where it enters; exempt envelopes are the checker's `exempt_conflict`."""
        for p0, p1 in itertools.pairwise(points):
            key = (p0, p1)
            if key not in self._edge_cache:
                self._edge_cache[key] = self.checker.first_conflict(p0, p1)
            hit = self._edge_cache[key]
            if hit is not None:
                return hit, p0[2] + hit.entry_t * (p1[2] - p0[2])
        return None

    def _count_conflicts(self, points: Sequence[Point3]) -> tuple[int, set[int]]:
        seen = self.checker.entered(points)
        return len(seen), seen

    def _heuristic(self, position: Point3, pending: tuple[Point3 | None, ...]) -> float:
        points = [position]
        z = position[2]
        for target in pending:
            resolved = self._resolve(target, z)
            points.append(resolved)
            z = resolved[2]
        return self._energy(points) + self._landing_energy(z)

    def _landing_energy(self, z: float) -> float:
        if not self.goal.column:
            return 0.0
        return self.rates.segment_wh(0.0, self.goal.z - z)

    # -- candidates (paper 4.2.3) ------------------------------------------------------------
    def _ellipse(self, envelope: int, grow: float) -> Ellipse:
        return self.layer.ellipse(envelope, grow)

    def _grow_outside(self, envelope: int, *points: Point3) -> float | None:
        """The search margin for this envelope, shrunk (down to the hard margin) until every
        point given lies outside the grown ellipse; None when even the hard margin holds one."""
        grow, hard = self.margins.grow_m + TANGENT_CLEARANCE_M, self.margins.hard_m

        def outside(g: float) -> bool:
            e = self._ellipse(envelope, g)
            return not any(e.contains(q[0], q[1]) for q in points)

        if outside(grow):
            return grow
        if not outside(hard):
            return None
        lo, hi = hard, grow
        for _ in range(12):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if outside(mid) else (lo, mid)
        return lo

    def _candidates(
        self, state: _State, target: Point3, envelope: int, cruise_z: float
    ) -> list[_State]:
        """Fly-around points on both sides at the height where the conflict happens, and the
        fly-over pair, ordered for the paper's strategy by rules 1-4 and Algorithm 3."""
        building = self.building_ids[int(self.layer.owner[envelope])]
        p = state.position
        grow = self._grow_outside(envelope, p, target)
        if grow is None:
            return []
        ellipse = self._ellipse(envelope, grow)
        around: list[tuple[tuple[Any, ...], _State]] = []
        for side in (1, -1):
            corners = fly_around_points(ellipse, (p[0], p[1]), (target[0], target[1]), side)
            if corners is None:
                continue
            points = tuple((x, y, cruise_z) for x, y in corners)
            what = "the envelope"
            blockers = self._blockers(points)
            if blockers:
                cluster = self._cluster_fly_around(envelope, blockers, p, target, side, cruise_z)
                if cluster is None:
                    continue
                points, size = cluster
                what = f"a cluster of {size} envelopes too close to pass between"
            child = self._push_targets(
                state,
                points,
                Decision(
                    DecisionAction.FLY_AROUND,
                    building,
                    f"{'left' if side > 0 else 'right'} of {what} at {cruise_z:.1f} m",
                ),
            )
            key = (
                self._paper_key(state, points, target) if self.s.strategy is Strategy.PAPER else ()
            )
            around.append((key, child))
        around.sort(key=lambda item: item[0])
        over = self._fly_over(state, target, envelope, building)
        children = [child for _, child in around]
        if over is not None and self.s.strategy is Strategy.PAPER and around:
            if self._paper_prefers_over(state, around[0][1], over, target):
                children.insert(0, over)
            else:
                children.insert(1, over)
        elif over is not None:
            children.append(over)
        for child in children:
            child.last_avoided = envelope
        return children

    def _blockers(self, points: Sequence[Point3]) -> set[int]:
        """Envelopes that hold any of the points (where no waypoint may be)."""
        found: set[int] = set()
        for q in points:
            found.update(self.checker.envelopes_holding(q))
        return found

    def _cluster_fly_around(
        self, envelope: int, blockers: set[int], p: Point3, target: Point3, side: int, z: float
    ) -> tuple[tuple[Point3, ...], int] | None:
        """Fly around the convex hull of an envelope and the neighbours its own fly-around
        points fall into, growing the cluster until the points are free (a tangent method
        otherwise shuttles between two obstacles that stand too close to pass between)."""
        cluster = {envelope} | blockers
        grow = self.margins.grow_m + TANGENT_CLEARANCE_M
        for _ in range(MAX_CLUSTER_ROUNDS):
            vertices = [v for e in sorted(cluster) for v in ellipse_polygon(self._ellipse(e, grow))]
            hull = shapely.convex_hull(shapely.multipoints(np.asarray(vertices)))
            if not isinstance(hull, shapely.Polygon):
                return None
            ring = list(shapely.geometry.polygon.orient(hull, 1.0).exterior.coords)[:-1]
            corners = polygon_fly_around(ring, (p[0], p[1]), (target[0], target[1]), side)
            if corners is None:
                return None
            points = tuple((x, y, z) for x, y in corners)
            more = self._blockers(points) - cluster
            if not more:
                return points, len(cluster)
            cluster |= more
        return None

    def _exact_candidates(self, state: _State, target: Point3, envelope: int) -> list[_State]:
        """Fly-around points for a building next to the start or goal, around its exact zone
        (footprint grown by r and the margins) rather than its envelope."""
        # The smallest rectangle round the zone: few corners, and all of them outside it.
        zone = shapely.oriented_envelope(
            self.layer.exact_zone(envelope).buffer(
                self.margins.hard_m + TANGENT_CLEARANCE_M, quad_segs=2
            )
        )
        if not isinstance(zone, shapely.Polygon):
            return []
        ring = list(shapely.geometry.polygon.orient(zone, 1.0).exterior.coords)[:-1]
        p = state.position
        building = self.building_ids[int(self.layer.owner[envelope])]
        children = []
        for side in (1, -1):
            corners = polygon_fly_around(ring, (p[0], p[1]), (target[0], target[1]), side)
            if corners is None:
                continue
            points = tuple((x, y, p[2]) for x, y in corners)
            child = self._push_targets(
                state,
                points,
                Decision(
                    DecisionAction.FLY_AROUND,
                    building,
                    f"{'left' if side > 0 else 'right'} of the building next to the start or goal",
                ),
            )
            child.last_avoided = envelope
            children.append(child)
        return children

    def _keep_out_candidates(self, state: _State, target: Point3) -> list[_State]:
        """Waypoints round a keep-out in the way: its corners at the current height (the
        checker's nodes of the visibility graph), the KEEP_OUT_CANDIDATES that make the
        shortest way on through them first."""
        if len(state.pending) >= MAX_PENDING:
            return []
        p, z = state.position, state.position[2]
        corners = self.checker.keep_out_corners(z, TANGENT_CLEARANCE_M)
        corners.sort(key=lambda c: math.dist(p[:2], c) + math.dist(c, target[:2]))
        children = []
        for x, y in corners:
            waypoint = (x, y, z)
            if math.dist(p[:2], (x, y)) < 1e-6 or not self.checker.point_clear(waypoint):
                continue
            decision = Decision(
                DecisionAction.FLY_AROUND, None, f"round restricted airspace at {z:.1f} m"
            )
            children.append(self._push_targets(state, (waypoint,), decision))
            if len(children) == KEEP_OUT_CANDIDATES:
                break
        return children

    def _push_targets(
        self, state: _State, points: tuple[Point3, ...], decision: Decision
    ) -> _State:
        # The new state replaces `state` in the chain: same position, reached by the same edge.
        return _State(
            state.position,
            points + state.pending,
            state.g,
            state.parent,
            state.via,
            (*state.decisions, decision),
            state.last_avoided,
        )

    def _fly_over(
        self, state: _State, target: Point3, envelope: int, building: str
    ) -> _State | None:
        if not self.s.allow_fly_over:
            return None
        p = state.position
        top = float(self.layer.top[envelope])
        ceiling = self.checker.ceiling_m
        z_over = max(top + self.margins.top_m, p[2], self.s.cruise_altitude_m)
        if z_over >= ceiling:
            self.refusals.append(
                Decision(
                    DecisionAction.FLY_OVER_REFUSED,
                    building,
                    f"would need {z_over:.1f} m, at or above the ceiling {ceiling:.1f} m",
                )
            )
            return None
        decision = Decision(DecisionAction.FLY_OVER, building, f"over the roof at {z_over:.1f} m")
        pair = self._over_pair(envelope, p, target, z_over)
        if pair is not None and self._edge(p, pair[0]) is not None:
            return self._push_targets(state, pair, decision)
        # Too close to climb in time: start the climb one waypoint back, where the edge that
        # brought us here began, if the line from there allows it.
        parent = state.parent
        if parent is None:
            return None
        pair = self._over_pair(envelope, parent.position, target, z_over)
        if pair is None or self._edge(parent.position, pair[0]) is None:
            return None
        return _State(
            parent.position,
            pair + state.pending,
            parent.g,
            parent.parent,
            parent.via,
            (*parent.decisions, *state.decisions, decision),
            parent.last_avoided,
        )

    def _over_pair(
        self, envelope: int, p: Point3, target: Point3, z_over: float
    ) -> tuple[Point3, Point3] | None:
        """The fly-over pair P, Q: where the line p -> target enters and leaves the envelope,
        at the fly-over height (paper Fig. 7)."""
        grow = self._grow_outside(envelope, p, target)
        if grow is None:
            return None
        crossing = line_crossing(
            self._ellipse(envelope, grow), (p[0], p[1]), (target[0], target[1])
        )
        if crossing is None or crossing[0] <= 0.0 or crossing[1] >= 1.0:
            return None
        t_in, t_out = crossing
        dx, dy = target[0] - p[0], target[1] - p[1]
        return (
            (p[0] + dx * t_in, p[1] + dy * t_in, z_over),
            (p[0] + dx * t_out, p[1] + dy * t_out, z_over),
        )

    def _paper_key(
        self, state: _State, points: tuple[Point3, ...], target: Point3
    ) -> tuple[Any, ...]:
        """Rules 1-4: fewest conflicts on the origin tangent, avoid the last obstacle avoided,
        fewest conflicts on the end tangent, shortest."""
        first_leg = [state.position, points[0]]
        rest = [*points, target]
        origin_count, origin_hits = self._count_conflicts(first_leg)
        end_count, _ = self._count_conflicts(rest)
        hits_last = state.last_avoided is not None and state.last_avoided in origin_hits
        length = sum(math.dist(a, b) for a, b in itertools.pairwise([state.position, *rest]))
        return (origin_count, hits_last, end_count, length)

    def _paper_prefers_over(
        self, state: _State, around: _State, over: _State, target: Point3
    ) -> bool:
        """Algorithm 3 (with the ceiling reading of NOTES.md already applied when making P, Q)."""
        p = state.position
        if p[2] > self.s.cruise_altitude_m + 1e-6:
            return False
        pushed = len(around.pending) - len(state.pending)
        around_points = [p, *(self._resolve(q, p[2]) for q in around.pending[:pushed]), target]
        over_points = [over.position, *(self._resolve(q, p[2]) for q in over.pending[:2]), target]
        around_energy = self._energy(around_points)
        over_energy = self._energy(over_points)
        _, after_over = self._count_conflicts(over_points[-2:])
        if any(self.layer.top[e] > self.s.cruise_altitude_m for e in after_over):
            return over_energy < around_energy
        around_count, _ = self._count_conflicts(around_points)
        over_count, _ = self._count_conflicts(over_points)
        if around_count == over_count:
            return over_energy < around_energy
        return around_count > over_count

    # -- the search --------------------------------------------------------------------------
    def _key(self, state: _State) -> tuple[Any, ...]:
        def r(p: Point3 | None) -> tuple[float, ...] | None:
            return None if p is None else (round(p[0], 2), round(p[1], 2), round(p[2], 2))

        # Only the next target: states that differ deeper in their stacks are, in practice,
        # the same detour reached twice, and keeping both makes the search exponential.
        return (r(state.position), r(state.pending[0]) if state.pending else None)

    def _expand(self, state: _State) -> list[_State]:
        target = self._resolve(state.pending[0], state.position[2])
        points = self._edge(state.position, target)
        if points is None and state.pending[0] is not None and target[2] < state.position[2]:
            # No room to descend to a waypoint made lower down: pass it at this height, as
            # the paper keeps the fly-over height (its h_p term).
            target = (target[0], target[1], state.position[2])
            points = self._edge(state.position, target)
        if points is None:
            return []
        polyline = [state.position, *points]
        found = self._first_conflict(polyline)
        at_cruise = state.position[2] >= self.s.cruise_altitude_m - 1e-6
        if found is None:
            exact = self.checker.exempt_conflict(polyline)
            if exact is not None:
                return self._exact_candidates(state, target, exact)
            if not self.checker.keep_out_clear(polyline):
                return self._keep_out_candidates(state, target)
            energy = self._energy(polyline)
            child = _State(
                target,
                state.pending[1:],
                state.g + energy,
                state,
                tuple(points),
                (),
                state.last_avoided,
            )
            return [child]
        conflict, entry_z = found
        envelope = conflict.envelope
        self.conflict_counts[envelope] = self.conflict_counts.get(envelope, 0) + 1
        if len(state.pending) >= MAX_PENDING:
            return []
        # Fly around at the current flight height (paper 4.2.3); only while still climbing
        # out below cruise altitude is that the height where the conflict happens.
        return self._candidates(
            state, target, envelope, state.position[2] if at_cruise else entry_z
        )

    def run(self) -> SearchResult | SearchFailure:
        root = _State(self.start, (None,), 0.0)
        counter = itertools.count()
        closed: set[tuple[Any, ...]] = set()
        frontier: list[tuple[float, int, _State]] = []
        stack: list[_State] = []
        best_first = self.s.strategy is Strategy.ENERGY

        def push(state: _State) -> None:
            if best_first:
                state.f = state.g + self._heuristic(state.position, state.pending)
                heapq.heappush(frontier, (state.f, next(counter), state))
            else:
                stack.append(state)

        push(root)
        allowance = _Allowance(self.s, best_first)
        while frontier or stack:
            if time.monotonic() > self.s.deadline:
                return SearchFailure(
                    FailureReason.BUDGET_EXHAUSTED,
                    "the planning time budget ran out",
                    self._most_blocking(),
                )
            state = heapq.heappop(frontier)[2] if best_first else stack.pop()
            if not state.pending:
                return self._result(state)
            key = self._key(state)
            if key in closed:
                continue
            closed.add(key)
            if allowance.spent(state):
                break
            children = self._expand(state)
            for child in children if best_first else reversed(children):
                if self._key(child) not in closed:
                    push(child)
        blocking = self._most_blocking()
        name = self.building_ids[int(self.layer.owner[blocking])] if blocking is not None else None
        return SearchFailure(
            FailureReason.BLOCKED,
            "no way around or over the buildings below the ceiling"
            + (f" (blocked most by building {name!r})" if name else ""),
            blocking,
            tuple(self.refusals[:10]),
        )

    def _most_blocking(self) -> int | None:
        if not self.conflict_counts:
            return None
        return max(self.conflict_counts, key=lambda e: self.conflict_counts[e])

    def shortcut(self, points: Sequence[Point3]) -> list[Point3]:
        """String-pulling: drop waypoints that a clear straight level segment can skip. The
        tangent search commits to waypoints one obstacle at a time; skipping the ones that
        later turned out unnecessary shortens the path and removes the sharp reversals that a
        turning radius cannot fly."""
        return self.checker.pull_taut(points, level_only=True)

    def _result(self, state: _State) -> SearchResult:
        chain: list[_State] = []
        node: _State | None = state
        while node is not None:
            chain.append(node)
            node = node.parent
        chain.reverse()
        points: list[Point3] = [self.start]
        decisions: list[Decision] = []
        for node in chain[1:]:
            points.extend(node.via)
        for node in chain:
            decisions.extend(node.decisions)
        return SearchResult(tuple(self.shortcut(points)), tuple(decisions))
