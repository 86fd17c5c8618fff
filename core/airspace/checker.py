"""The one rule of what is clear: whether a point, a straight segment or a flown path keeps out of
everything the planner must keep out of.

Injected the way OMPL injects a state validity checker: the waypoint search, the visibility
graph, the planner's smoothing step and the benchmark's baselines never test an envelope
themselves, they ask an `AirspaceChecker`. A checker is made for one set of `Margins` (the
planner makes one per attempt, as its margins differ) and holds:

- the envelope layer of one safety distance and the margins kept from it: `grow_m` from
  straight segments (room for the Dubins rounding of their corners), `hard_m` from waypoints
  and flown samples (covers the chord between two samples), `top_m` over the tops;
- the exemptions near the leg's ends: an envelope whose grown ellipse holds the start or the
  goal (a pad beside a building) cannot be flown around by tangents from there, so segments are
  held to that building's exact safety zone instead (`exempt`, see `for_leg`);
- the ceiling: nothing above it is clear;
- `keep_out`: further airspace to keep out of, each a `KeepOut` (the extension point for
  restriction volumes and coverage, see there).

The rules, stated once:

- **point** (a waypoint, a graph node): at or below the ceiling, outside every envelope grown by
  `hard_m` with its top raised by `top_m` (exempt ones included: exemptions are for the
  segments that leave or reach the ends), and clear of every keep-out.
- **segment**: both ends at or below the ceiling; it enters no non-exempt envelope grown by
  `grow_m` (top raised by `top_m`), except that an envelope whose grown ellipse holds one of
  the segment's own ends is held to `hard_m` (a waypoint made for a neighbour may sit in this
  one's margin: leaving or reaching the margin is allowed, coming closer than `hard_m` is
  not); it stays out of the exempt envelopes' exact zones grown by `hard_m`; clear of every
  keep-out. With `hard_m == grow_m` the end relaxation does nothing (the baselines' rule).
- **flown samples**: every sample between the ground and the ceiling (a Dubins profile's
  vertical arcs may overshoot the waypoints' heights), outside every non-exempt envelope grown
  by `hard_m` sideways and over the top, outside the exempt envelopes' exact zones grown by
  `hard_m`, and clear of every keep-out.

Safety is not judged here: every returned path is verified against the real prisms by
`core.verify`, which shares nothing with this module. These rules keep the planner's own
geometry consistent, so that what the search accepts the smoothing step keeps and the verifier
passes.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from core.airspace.obstacles import EnvelopeLayer, SegmentConflict
from core.model import FloatArray

Point2 = tuple[float, float]
Point3 = tuple[float, float, float]

OVER_TOP_M = 1.0
SCALAR_SEGMENTS = 16
"""Up to this many segments, `segments_clear` asks `segment_clear` of each (the grid's broad
phase is cheaper than a tree query for a few)."""
"""How much higher than the hard margin a segment or waypoint passes over an envelope's top."""


def hard_margin_m(sample_step_m: float) -> float:
    """How far outside an envelope every flown sample stays: covers the chord between two
    samples `sample_step_m` apart, plus half a metre."""
    return 0.5 + 0.25 * sample_step_m


@dataclass(frozen=True)
class Margins:
    """How far (m) the planner keeps outside the envelopes, which already enclose every
    building grown by the safety distance.

    `grow_m`: from straight segments, sideways; `hard_m` (<= `grow_m`): from waypoints and
    flown samples, and from an envelope that holds a segment's own end; `top_m`: over the tops
    (of segments and waypoints; flown samples keep `hard_m` there too)."""

    grow_m: float
    hard_m: float
    top_m: float

    def __post_init__(self) -> None:
        values = (self.grow_m, self.hard_m, self.top_m)
        if not all(math.isfinite(v) and v >= 0.0 for v in values):
            raise ValueError(f"margins must be finite and >= 0, got {values}")
        if self.hard_m > self.grow_m:
            raise ValueError(f"hard_m {self.hard_m} exceeds grow_m {self.grow_m}")

    @classmethod
    def for_search(cls, sample_step_m: float, corner_m: float) -> Margins:
        """The planner's margins: `hard_m` from the sample step, `grow_m` that plus `corner_m`
        (room for the Dubins turns to round a corner), `top_m` the hard margin plus
        `OVER_TOP_M`."""
        hard = hard_margin_m(sample_step_m)
        return cls(grow_m=hard + corner_m, hard_m=hard, top_m=hard + OVER_TOP_M)


class KeepOut(Protocol):
    """Airspace to keep out of besides the buildings: the extension point of the checker.

    Meant for restriction volumes (a no-fly polygon or circle between a floor and a ceiling, an
    altitude limit over an area), built for a leg from the volumes active at any moment of the
    window in which it is flown, and for the outside of a city's coverage area (nothing the
    service was not told about is free air). The checker asks every keep-out after the
    envelopes, in each of its three rules; the visibility graph takes `corners` as nodes, so
    the fallback can route round one. The tangent waypoint search takes the corners nearest
    the way on as waypoints where a keep-out blocks a segment (`core.leg.search`).
    """

    def point_clear(self, point: Point3) -> bool:
        """Whether a waypoint there keeps out."""
        ...

    def segment_clear(self, p0: Point3, p1: Point3) -> bool:
        """Whether the straight segment keeps out."""
        ...

    def samples_clear(self, samples: FloatArray) -> bool:
        """Whether every flown sample ((N, 3) array) keeps out."""
        ...

    def corners(self, altitude_m: float, margin_m: float) -> Sequence[Point2]:
        """Points just outside what it keeps out at `altitude_m`, `margin_m` or more away:
        nodes of a visibility graph round it (a convex outline's vertices pushed out)."""
        ...


@runtime_checkable
class BatchKeepOut(KeepOut, Protocol):
    """A `KeepOut` that also answers for many waypoints or segments at once (a restriction
    volume set: one bulk query of its tree instead of one per segment, which was most of the
    cost of a visibility graph among volumes). The checker uses these where a keep-out has
    them, by the same rules as `point_clear` and `segment_clear`."""

    def points_clear(self, points: FloatArray) -> np.ndarray:
        """`point_clear` of each row of an (N, 3) array."""
        ...

    def segments_clear(self, ends: FloatArray) -> np.ndarray:
        """`segment_clear` of each row x0, y0, z0, x1, y1, z1 of an (N, 6) array."""
        ...


def pull_taut(
    count: int, can_jump: Callable[[int, int], bool], lookahead: int | None = None
) -> list[int]:
    """Greedy string pulling over `count` points: from each kept point, jump to the farthest
    later point (at most `lookahead` ahead) that `can_jump(i, j)` allows; a step to the next
    point is always taken. Returns the kept indices, first and last included.

    The result is a subsequence; where `can_jump` is "the segment is clear", every kept
    segment is clear or was a segment of the input, and by the triangle inequality the
    polyline is never longer than the input's."""
    if count == 0:
        return []
    kept = [0]
    i = 0
    while i < count - 1:
        j = count - 1 if lookahead is None else min(count - 1, i + lookahead)
        while j > i + 1 and not can_jump(i, j):
            j -= 1
        kept.append(j)
        i = j
    return kept


class AirspaceChecker:
    """Whether points, segments and flown samples are clear (the module docstring states the
    rules). Cheap to make, and keeps no state of its own between queries."""

    def __init__(
        self,
        layer: EnvelopeLayer,
        margins: Margins,
        ceiling_m: float,
        *,
        exempt: frozenset[int] = frozenset(),
        keep_out: Sequence[KeepOut] = (),
    ) -> None:
        self.layer = layer
        """The envelopes: their geometry is what waypoints are made from."""
        self.margins = margins
        self.ceiling_m = ceiling_m
        self.exempt = exempt
        self.keep_out = tuple(keep_out)

    @classmethod
    def for_leg(
        cls,
        layer: EnvelopeLayer,
        margins: Margins,
        ceiling_m: float,
        start: Sequence[float],
        goal: Sequence[float],
        keep_out: Sequence[KeepOut] = (),
    ) -> AirspaceChecker:
        """The checker of one leg: envelopes whose grown ellipse holds the start or the goal
        (a pad beside a building) are exempt, held to their buildings' exact zones."""
        grow, hard = margins.grow_m, margins.hard_m
        exempt = frozenset(
            layer.containing((start[0], start[1], 0.0), grow, hard)
            + layer.containing((goal[0], goal[1], 0.0), grow, hard)
        )
        return cls(layer, margins, ceiling_m, exempt=exempt, keep_out=keep_out)

    # -- points ------------------------------------------------------------------------------
    def point_clear(self, point: Sequence[float]) -> bool:
        if float(point[2]) > self.ceiling_m:
            return False
        if self.envelopes_holding(point):
            return False
        p = (float(point[0]), float(point[1]), float(point[2]))
        return all(k.point_clear(p) for k in self.keep_out)

    def envelopes_holding(self, point: Sequence[float]) -> list[int]:
        """The envelopes (grown by `hard_m`, tops by `top_m`) a waypoint there would be in."""
        return self.layer.containing(point, self.margins.hard_m, self.margins.top_m)

    # -- segments ----------------------------------------------------------------------------
    def first_conflict(self, p0: Sequence[float], p1: Sequence[float]) -> SegmentConflict | None:
        """The first non-exempt envelope the straight segment enters by the segment rule (the
        one the search goes round next), or None."""
        margins = self.margins
        hits = self.layer.segment_conflicts(p0, p1, margins.grow_m, margins.top_m, skip=self.exempt)
        for hit in hits:
            if hit.entry_t > 1e-9 and hit.exit_t < 1.0 - 1e-9:
                return hit
            # The segment starts or ends in this envelope's margin: the hard margin holds.
            if self.layer.segment_conflicts(
                p0, p1, margins.hard_m, margins.top_m, only=(hit.envelope,)
            ):
                return hit
        return None

    def exempt_conflict(self, points: Sequence[Sequence[float]]) -> int | None:
        """The exempt envelope whose exact zone (grown by `hard_m`) the polyline enters."""
        for envelope in self.exempt:
            for p0, p1 in itertools.pairwise(points):
                if self.layer.exact_segment_conflict(p0, p1, (envelope,), self.margins.hard_m):
                    return envelope
        return None

    def keep_out_clear(self, points: Sequence[Sequence[float]]) -> bool:
        """Whether the polyline keeps out of every keep-out."""
        if not self.keep_out:
            return True
        for a, b in itertools.pairwise(points):
            p0 = (float(a[0]), float(a[1]), float(a[2]))
            p1 = (float(b[0]), float(b[1]), float(b[2]))
            if not all(k.segment_clear(p0, p1) for k in self.keep_out):
                return False
        return True

    def segment_clear(self, p0: Sequence[float], p1: Sequence[float]) -> bool:
        return (
            float(p0[2]) <= self.ceiling_m
            and float(p1[2]) <= self.ceiling_m
            and self.first_conflict(p0, p1) is None
            and self.exempt_conflict((p0, p1)) is None
            and self.keep_out_clear((p0, p1))
        )

    def segments_clear(self, ends: FloatArray) -> np.ndarray:
        """`segment_clear` for many segments at once ((N, 6) array: x0, y0, z0, x1, y1, z1 per
        row), by the same rule: the envelopes in one vectorised broad and narrow phase, the
        exempt zones and the keep-outs one segment at a time where they can matter. What a
        visibility graph checks its edges with."""
        ends = np.asarray(ends, dtype=float).reshape(-1, 6)
        if len(ends) <= SCALAR_SEGMENTS:
            return np.array([self.segment_clear(*_pair(row)) for row in ends], dtype=bool)
        margins, layer = self.margins, self.layer
        clear = (ends[:, 2] <= self.ceiling_m) & (ends[:, 5] <= self.ceiling_m)
        seg, env = layer.segment_pairs(ends, margins.grow_m, margins.top_m)
        exempt = np.isin(env, np.fromiter(self.exempt, dtype=np.int64, count=len(self.exempt)))
        near_exempt = np.unique(seg[exempt])
        seg, env = seg[~exempt], env[~exempt]
        lo, hi = layer.pair_intervals(seg, env, ends, margins.grow_m, margins.top_m)
        hit = lo < hi
        inner = hit & (lo > 1e-9) & (hi < 1.0 - 1e-9)
        clear[seg[inner]] = False
        # A segment that starts or ends in an envelope's margin: the hard margin holds there.
        at_end = hit & ~inner
        lo, hi = layer.pair_intervals(seg[at_end], env[at_end], ends, margins.hard_m, margins.top_m)
        clear[seg[at_end][lo < hi]] = False
        for i in near_exempt.tolist():
            if clear[i] and self.exempt_conflict(_pair(ends[i])) is not None:
                clear[i] = False
        for k in self.keep_out:
            left = np.flatnonzero(clear)
            if isinstance(k, BatchKeepOut):
                clear[left] = k.segments_clear(ends[left])
            else:
                for i in left.tolist():
                    clear[i] = k.segment_clear(*_pair(ends[i]))
        return clear

    def points_clear(self, points: FloatArray) -> np.ndarray:
        """`point_clear` for many points at once ((N, 3) array), by the same rule."""
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        margins = self.margins
        inside = self.layer.points_inside(points, margins.hard_m, margins.top_m)
        clear: np.ndarray = (points[:, 2] <= self.ceiling_m) & ~inside
        for k in self.keep_out:
            left = np.flatnonzero(clear)
            if isinstance(k, BatchKeepOut):
                clear[left] = k.points_clear(points[left])
            else:
                for i in left.tolist():
                    p = (float(points[i, 0]), float(points[i, 1]), float(points[i, 2]))
                    clear[i] = k.point_clear(p)
        return clear

    def entered(self, points: Sequence[Sequence[float]]) -> set[int]:
        """Every non-exempt envelope (grown by `grow_m`) the polyline enters at all, with no
        relaxation at the ends: what the paper's rules 1-4 count."""
        seen: set[int] = set()
        margins = self.margins
        for p0, p1 in itertools.pairwise(points):
            for hit in self.layer.segment_conflicts(
                p0, p1, margins.grow_m, margins.top_m, skip=self.exempt
            ):
                seen.add(hit.envelope)
        return seen

    def pull_taut(
        self,
        points: Sequence[Point3],
        *,
        level_only: bool = False,
        lookahead: int | None = None,
    ) -> list[Point3]:
        """String pulling (`pull_taut`) with clear segments; with `level_only`, a jump is
        taken only over points at the same altitude (so a climb or a descent is never cut)."""

        def can_jump(i: int, j: int) -> bool:
            if level_only and any(abs(q[2] - points[i][2]) >= 1e-6 for q in points[i : j + 1]):
                return False
            return self.segment_clear(points[i], points[j])

        return [points[k] for k in pull_taut(len(points), can_jump, lookahead)]

    # -- flown samples -----------------------------------------------------------------------
    def samples_clear(self, samples: FloatArray) -> bool:
        heights = samples[:, 2]
        if len(heights) and not (heights.max() <= self.ceiling_m and heights.min() >= 0.0):
            return False
        hard = self.margins.hard_m
        layer = self.layer
        if layer.first_point_conflict(samples, hard, hard, skip=self.exempt) is not None:
            return False
        if self.exempt and layer.exact_samples_conflict(samples, self.exempt, hard) is not None:
            return False
        return all(k.samples_clear(samples) for k in self.keep_out)

    def first_touched(self, samples: FloatArray) -> int | None:
        """The envelope the first sample that is not clear is too close to (None when every
        sample is clear, or the first one that is not is kept out by a keep-out only): names
        the building a failure is about."""
        hard = self.margins.hard_m
        found = self.layer.first_point_conflict(samples, hard, hard, skip=self.exempt)
        exact = (
            self.layer.exact_samples_conflict(samples, self.exempt, hard) if self.exempt else None
        )
        hits = [hit for hit in (found, exact) if hit is not None]
        return min(hits)[1] if hits else None

    # -- what stands in the way, for graphs round it -----------------------------------------
    def envelopes_near(
        self, start: Point2, goal: Point2, reach_m: float, altitude_m: float
    ) -> np.ndarray:
        """The non-exempt envelopes standing at `altitude_m` (top raised by `top_m`) whose
        centre is within `reach_m` plus their semi-major axis of the segment start-goal: what
        a level path there must go round. Asked of the layer's tree, so it costs in proportion
        to the envelopes near the leg, not to the city."""
        layer = self.layer
        found = layer.near_box(start, goal, reach_m)
        sx, sy = start
        dx, dy = goal[0] - sx, goal[1] - sy
        length2 = max(dx * dx + dy * dy, 1e-12)
        cx, cy = layer.cx[found], layer.cy[found]
        t = np.clip(((cx - sx) * dx + (cy - sy) * dy) / length2, 0.0, 1.0)
        off = np.hypot(cx - (sx + t * dx), cy - (sy + t * dy))
        near = (off < reach_m + layer.a[found]) & (
            layer.top[found] + self.margins.top_m > altitude_m
        )
        chosen = found[near]
        if self.exempt:
            chosen = chosen[~np.isin(chosen, list(self.exempt))]
        return np.sort(chosen)

    def keep_out_corners(self, altitude_m: float, extra_m: float) -> list[Point2]:
        """Nodes round every keep-out at `altitude_m`, `grow_m` plus `extra_m` outside it."""
        margin = self.margins.grow_m + extra_m
        return [c for k in self.keep_out for c in k.corners(altitude_m, margin)]


def _pair(row: FloatArray) -> tuple[Point3, Point3]:
    """The two ends of a segment given as a row x0, y0, z0, x1, y1, z1."""
    x0, y0, z0, x1, y1, z1 = (float(v) for v in row)
    return (x0, y0, z0), (x1, y1, z1)
