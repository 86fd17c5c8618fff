"""The planner's view of a city: envelopes around buildings, indexed for fast conflict queries.

An `ObstacleIndex` is built once per set of buildings and reused for many legs (and threads).
For each safety distance it lazily builds an `EnvelopeLayer`: every building's elliptic-cylinder
envelope (enclosing the footprint grown by r, up to `h + r`), held as numpy arrays for a
vectorised narrow phase behind a shapely STRtree broad phase, so a query costs in proportion to
the buildings near it, not to the size of the city.

Long or bent footprints are badly served by one ellipse (an L-shaped block's ellipse swallows the
street beside it), so a footprint whose ellipse is much larger than its grown outline is split
into parts, each with its own envelope. Every part's envelope still encloses that part grown by
r, and the parts cover the footprint, so the union of envelopes encloses the grown footprint.

Envelopes are the planner's approximation only: safety is judged by `core.verify` against the
real prisms.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon
from shapely.geometry.base import BaseGeometry

from core.airspace.ellipse import Ellipse, unit_frame
from core.airspace.envelope import Envelope, fit_envelopes
from core.model import Building, FloatArray
from core.verify import PrismSet

SPLIT_AREA_RATIO = 1.8
"""An envelope whose ellipse area exceeds this multiple of its grown outline's area is split."""
SPLIT_MIN_SIZE_M = 30.0
"""Footprints whose envelope is shorter than this (major diameter) are never split."""
SPLIT_MAX_DEPTH = 3
SCALAR_CANDIDATES = 24
"""Up to this many candidates a segment query runs in plain Python; beyond, in numpy."""
GRID_BAND_M = 10.0
"""Grids are kept per band of roof height, so a query at altitude z meets only taller tops."""
GRID_CELL_M = 64.0
GRID_PAD_M = 32.0
"""The scalar queries of the waypoint search go through a uniform grid whose cells list every
envelope whose box, padded by this much, overlaps them: a dict lookup per cell the segment
crosses is far cheaper than a tree query for the handful of candidates a segment has. Queries
with a larger margin use the STRtree."""


@dataclass(frozen=True)
class SegmentConflict:
    """The first envelope a straight segment enters: its index in the layer and where (0-1)."""

    envelope: int
    entry_t: float
    exit_t: float


class _Part(NamedTuple):
    """A part of a building's footprint (valid: a polygon of a valid footprint, or a piece
    cut from one), with the building's height and id, as the envelope fit reads it."""

    footprint: Polygon
    height_m: float
    id: str


def _split_footprint(footprint: Polygon, envelope: Envelope) -> list[Polygon]:
    """Cut a footprint in two across its envelope's major axis, through the centre."""
    cx, cy = envelope.center_x_m, envelope.center_y_m
    ux, uy = math.cos(envelope.angle_rad), math.sin(envelope.angle_rad)
    big = 4.0 * envelope.semi_major_m + 10.0
    halves: list[Polygon] = []
    for sign in (1.0, -1.0):
        # A half-plane box on one side of the line through the centre perpendicular to u.
        corners = [
            (cx - uy * big, cy + ux * big),
            (cx + uy * big, cy - ux * big),
            (cx + uy * big + sign * ux * big, cy - ux * big + sign * uy * big),
            (cx - uy * big + sign * ux * big, cy + ux * big + sign * uy * big),
        ]
        part = footprint.intersection(Polygon(corners))
        halves.extend(_polygons(part))
    return halves


def _polygons(geometry: BaseGeometry, min_area_m2: float = 1e-6) -> list[Polygon]:
    """The polygons of `geometry` larger than `min_area_m2`. Crumbs of a split are dropped
    (their neighbour's envelope, grown by r, covers them); a building's own parts are all kept
    (`min_area_m2=0`): a 1 m x 0.1 um footprint is still a building."""
    if isinstance(geometry, Polygon):
        return [geometry] if not geometry.is_empty and geometry.area > min_area_m2 else []
    if hasattr(geometry, "geoms"):
        return [p for g in geometry.geoms for p in _polygons(g, min_area_m2)]
    return []


def _fit_city(
    buildings: Sequence[Building], safety_distance_m: float
) -> list[tuple[Envelope, Polygon, int]]:
    """Envelopes for every building (split where one ellipse fits badly), each with the part of
    the footprint it encloses and the index of its building. Fitted in batches: all parts of
    one split depth at once."""
    pending = [
        (part, index)
        for index, building in enumerate(buildings)
        for part in _polygons(building.footprint, min_area_m2=0.0)
    ]
    result: list[tuple[Envelope, Polygon, int]] = []
    r = safety_distance_m
    for depth in range(SPLIT_MAX_DEPTH + 1):
        if not pending:
            break
        pieces = [
            _Part(part, buildings[index].height_m, buildings[index].id) for part, index in pending
        ]
        envelopes = fit_envelopes(pieces, r)
        hulls = shapely.convex_hull(np.array([part for part, _ in pending], dtype=object))
        # A convex polygon grown by r has area A + P r + pi r^2.
        grown_area = shapely.area(hulls) + shapely.length(hulls) * r + math.pi * r * r
        following: list[tuple[Polygon, int]] = []
        for (part, index), envelope, grown in zip(
            pending, envelopes, grown_area.tolist(), strict=True
        ):
            ellipse_area = math.pi * envelope.semi_major_m * envelope.semi_minor_m
            wants_split = (
                depth < SPLIT_MAX_DEPTH
                and 2.0 * envelope.semi_major_m > SPLIT_MIN_SIZE_M
                and ellipse_area > SPLIT_AREA_RATIO * grown
            )
            halves = _split_footprint(part, envelope) if wants_split else []
            if len(halves) >= 2:
                following.extend((half, index) for half in halves)
            else:
                result.append((envelope, part, index))
        pending = following
    return result


def building_envelopes(
    buildings: Sequence[Building], safety_distance_m: float
) -> list[tuple[Envelope, ...]]:
    """Each building's envelopes at `safety_distance_m`, in building order: exactly those an
    `EnvelopeLayer` of these buildings keeps clear of (one, or several for a footprint that is
    split). Each building is fitted on its own, so any subset gives the same envelopes."""
    envelopes: list[list[Envelope]] = [[] for _ in buildings]
    for envelope, _part, owner in _fit_city(buildings, safety_distance_m):
        envelopes[owner].append(envelope)
    return [tuple(parts) for parts in envelopes]


class EnvelopeLayer:
    """All envelopes of a city for one safety distance, as arrays plus a spatial index.

    Queries take `grow_m`: the ellipses are tested with both semi-axes grown by that margin
    (the planner's search margin), and the tops raised by `grow_top_m`.
    """

    def __init__(self, buildings: Sequence[Building], safety_distance_m: float) -> None:
        self.safety_distance_m = safety_distance_m
        envelopes: list[Envelope] = []
        parts: list[Polygon] = []
        owners: list[int] = []
        for envelope, part, index in _fit_city(buildings, safety_distance_m):
            envelopes.append(envelope)
            parts.append(part)
            owners.append(index)
        self.envelopes: tuple[Envelope, ...] = tuple(envelopes)
        self.parts: tuple[Polygon, ...] = tuple(parts)
        self.owner = np.asarray(owners, dtype=np.int64)
        self.cx = np.array([e.center_x_m for e in envelopes], dtype=float)
        self.cy = np.array([e.center_y_m for e in envelopes], dtype=float)
        self.a = np.array([e.semi_major_m for e in envelopes], dtype=float)
        self.b = np.array([e.semi_minor_m for e in envelopes], dtype=float)
        self.cos = np.cos([e.angle_rad for e in envelopes]) if envelopes else np.zeros(0)
        self.sin = np.sin([e.angle_rad for e in envelopes]) if envelopes else np.zeros(0)
        self.top = np.array([e.top_m for e in envelopes], dtype=float)
        self.roof = np.array([e.roof_m for e in envelopes], dtype=float)
        # Plain lists of the same numbers for the scalar narrow phase, where a handful of
        # candidates makes numpy's per-call cost dominate.
        self._cx_list = self.cx.tolist()
        self._cy_list = self.cy.tolist()
        self._a_list = self.a.tolist()
        self._b_list = self.b.tolist()
        self._cos_list = np.asarray(self.cos, dtype=float).tolist()
        self._sin_list = np.asarray(self.sin, dtype=float).tolist()
        self._top_list = self.top.tolist()
        # Broad phase: the ellipses' bounding circles' boxes, queried with a distance.
        boxes = shapely.box(self.cx - self.a, self.cy - self.a, self.cx + self.a, self.cy + self.a)
        self._tree = shapely.STRtree(boxes)
        self._grids: dict[float, _Grid] = {}
        self._trees: dict[float, tuple[shapely.STRtree, np.ndarray]] = {}
        self._grid_lock = threading.Lock()
        # Exact zones are prepared, and a prepared geometry must not be shared between threads
        # (`core.airspace.prepared`): each thread builds and prepares its own.
        self._exact = threading.local()

    def __len__(self) -> int:
        return len(self.envelopes)

    def ellipse(self, envelope: int, grow_m: float, extra_m: float = 0.0) -> Ellipse:
        """The envelope's ellipse with both semi-axes grown by `grow_m` (then `extra_m`)."""
        return Ellipse(
            float(self.cx[envelope]),
            float(self.cy[envelope]),
            float(self.a[envelope]) + grow_m + extra_m,
            float(self.b[envelope]) + grow_m + extra_m,
            float(self.cos[envelope]),
            float(self.sin[envelope]),
        )

    # -- broad phase -------------------------------------------------------------------------
    def _grid_above(self, min_top_m: float) -> _Grid:
        """The grid of the envelopes whose top exceeds `min_top_m` (rounded down to a band):
        at cruise altitude the many low buildings of a city never become candidates."""
        band = max(0.0, math.floor(min_top_m / GRID_BAND_M) * GRID_BAND_M)
        with self._grid_lock:
            grid = self._grids.get(band)
            if grid is None:
                members = np.flatnonzero(self.top > band)
                grid = _Grid(members, self.cx, self.cy, self.a, GRID_CELL_M, GRID_PAD_M)
                self._grids[band] = grid
            return grid

    def _tree_above(self, min_top_m: float) -> tuple[shapely.STRtree, np.ndarray]:
        """A tree of the boxes of the envelopes whose top exceeds `min_top_m` (rounded down to
        a band), and their indices: the broad phase of batched queries at an altitude."""
        band = max(0.0, math.floor(min_top_m / GRID_BAND_M) * GRID_BAND_M)
        with self._grid_lock:
            found = self._trees.get(band)
            if found is None:
                members = np.flatnonzero(self.top > band)
                boxes = shapely.box(
                    self.cx[members] - self.a[members],
                    self.cy[members] - self.a[members],
                    self.cx[members] + self.a[members],
                    self.cy[members] + self.a[members],
                )
                found = (shapely.STRtree(boxes), members)
                self._trees[band] = found
            return found

    def near_segment(
        self, p0: Sequence[float], p1: Sequence[float], grow_m: float, min_top_m: float = 0.0
    ) -> np.ndarray:
        """Indices of envelopes whose bounding box comes within `grow_m` of the segment (xy),
        among those whose top exceeds `min_top_m` (and maybe a few lower ones)."""
        if len(self.envelopes) == 0:
            return np.zeros(0, dtype=np.int64)
        if grow_m <= GRID_PAD_M:
            grid = self._grid_above(min_top_m)
            return np.asarray(sorted(grid.along(p0[0], p0[1], p1[0], p1[1])), dtype=np.int64)
        if abs(p0[0] - p1[0]) < 1e-12 and abs(p0[1] - p1[1]) < 1e-12:
            geometry: BaseGeometry = shapely.Point(p0[0], p0[1])
        else:
            geometry = shapely.LineString([(p0[0], p0[1]), (p1[0], p1[1])])
        found = self._tree.query(geometry, predicate="dwithin", distance=grow_m + 1e-6)
        return np.asarray(found, dtype=np.int64)

    def near_box(self, p0: Sequence[float], p1: Sequence[float], reach_m: float) -> np.ndarray:
        """Indices of envelopes whose box meets the segment's box grown by `reach_m` (every
        one within `reach_m` of the segment, and more): a corridor round a leg, from the
        tree."""
        if len(self.envelopes) == 0:
            return np.zeros(0, dtype=np.int64)
        reach = reach_m + 1e-6
        box = shapely.box(
            min(p0[0], p1[0]) - reach,
            min(p0[1], p1[1]) - reach,
            max(p0[0], p1[0]) + reach,
            max(p0[1], p1[1]) + reach,
        )
        return np.asarray(self._tree.query(box), dtype=np.int64)

    # -- narrow phase ------------------------------------------------------------------------
    def _local(
        self, idx: np.ndarray, x: FloatArray, y: FloatArray, grow_m: float
    ) -> tuple[FloatArray, FloatArray]:
        """Coordinates of points in each envelope's unit-circle frame: shape (len(idx), N)."""
        return unit_frame(
            x[None, :] - self.cx[idx, None],
            y[None, :] - self.cy[idx, None],
            self.cos[idx, None],
            self.sin[idx, None],
            self.a[idx, None] + grow_m,
            self.b[idx, None] + grow_m,
        )

    def segment_conflicts(
        self,
        p0: Sequence[float],
        p1: Sequence[float],
        grow_m: float,
        grow_top_m: float,
        skip: Iterable[int] = (),
        only: Sequence[int] | None = None,
    ) -> list[SegmentConflict]:
        """Every envelope the segment enters, ordered by where it enters (among `only`, when
        given)."""
        idx = (
            np.asarray(only, dtype=np.int64)
            if only is not None
            else self.near_segment(p0, p1, grow_m, min(float(p0[2]), float(p1[2])) - grow_top_m)
        )
        skipped = set(skip)
        if skipped:
            idx = np.array([i for i in idx if int(i) not in skipped], dtype=np.int64)
        if len(idx) == 0:
            return []
        if len(idx) > SCALAR_CANDIDATES:
            return self._segment_conflicts_vectorised(idx, p0, p1, grow_m, grow_top_m)
        hits: list[SegmentConflict] = []
        x0, y0, z0 = float(p0[0]), float(p0[1]), float(p0[2])
        x1, y1, z1 = float(p1[0]), float(p1[1]), float(p1[2])
        dz = z1 - z0
        for i in idx.tolist():
            # The segment in the ellipse's unit-circle frame: |o + t d| < 1 inside.
            c, s_ = self._cos_list[i], self._sin_list[i]
            ga, gb = self._a_list[i] + grow_m, self._b_list[i] + grow_m
            cx, cy = self._cx_list[i], self._cy_list[i]
            ou, ov = unit_frame(x0 - cx, y0 - cy, c, s_, ga, gb)
            eu, ev = unit_frame(x1 - cx, y1 - cy, c, s_, ga, gb)
            du, dv = eu - ou, ev - ov
            qa = du * du + dv * dv
            qc = ou * ou + ov * ov - 1.0
            if qa < 1e-18:
                if qc >= 0.0:
                    continue
                t_in, t_out = -math.inf, math.inf
            else:
                qb = 2.0 * (ou * du + ov * dv)
                disc = qb * qb - 4.0 * qa * qc
                if disc <= 0.0:
                    continue
                root = math.sqrt(disc)
                t_in, t_out = (-qb - root) / (2.0 * qa), (-qb + root) / (2.0 * qa)
            # Below the raised top for t on one side of tz.
            top = self._top_list[i] + grow_top_m
            if abs(dz) > 1e-12:
                tz = (top - z0) / dz
                below_lo, below_hi = (-math.inf, tz) if dz > 0 else (tz, math.inf)
            elif z0 < top:
                below_lo, below_hi = -math.inf, math.inf
            else:
                continue
            lo = max(t_in, below_lo, 0.0)
            hi = min(t_out, below_hi, 1.0)
            if lo < hi:
                hits.append(SegmentConflict(i, lo, hi))
        hits.sort(key=lambda h: h.entry_t)
        return hits

    def _segment_conflicts_vectorised(
        self,
        idx: np.ndarray,
        p0: Sequence[float],
        p1: Sequence[float],
        grow_m: float,
        grow_top_m: float,
    ) -> list[SegmentConflict]:
        """`segment_conflicts` for many candidates at once (long segments), in numpy."""
        ends = np.array([[p0[0], p0[1], p0[2], p1[0], p1[1], p1[2]]], dtype=float)
        lo, hi = self.pair_intervals(
            np.zeros(len(idx), dtype=np.int64), idx, ends, grow_m, grow_top_m
        )
        hit = np.flatnonzero(lo < hi)
        order = hit[np.argsort(lo[hit], kind="stable")]
        return [SegmentConflict(int(idx[k]), float(lo[k]), float(hi[k])) for k in order]

    def segment_pairs(
        self, ends: FloatArray, grow_m: float, grow_top_m: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """The broad phase of many segments at once: (segment, envelope) index pairs whose
        envelope's box meets the segment's box grown by `grow_m` (every envelope the segment
        comes within `grow_m` of, and a few more: the narrow phase sorts them out), among the
        envelopes whose top raised by `grow_top_m` exceeds the lowest end (and maybe a few
        lower). `ends` is (N, 6): x0, y0, z0, x1, y1, z1 per row."""
        if len(self.envelopes) == 0 or len(ends) == 0:
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
        reach = grow_m + 1e-6
        boxes = shapely.box(
            np.minimum(ends[:, 0], ends[:, 3]) - reach,
            np.minimum(ends[:, 1], ends[:, 4]) - reach,
            np.maximum(ends[:, 0], ends[:, 3]) + reach,
            np.maximum(ends[:, 1], ends[:, 4]) + reach,
        )
        tree, members = self._tree_above(float(np.min(ends[:, [2, 5]])) - grow_top_m)
        seg, found = tree.query(boxes)
        env = members[found]
        return np.asarray(seg, dtype=np.int64), np.asarray(env, dtype=np.int64)

    def pair_intervals(
        self, seg: np.ndarray, env: np.ndarray, ends: FloatArray, grow_m: float, grow_top_m: float
    ) -> tuple[FloatArray, FloatArray]:
        """The narrow phase of many (segment, envelope) pairs at once: for each, the part
        [lo, hi] of the segment (0-1) inside the envelope grown by `grow_m` and below its top
        raised by `grow_top_m` (lo >= hi: it does not enter). The arithmetic of the scalar
        `segment_conflicts`, so both agree."""
        x0, y0, z0 = ends[seg, 0], ends[seg, 1], ends[seg, 2]
        x1, y1, z1 = ends[seg, 3], ends[seg, 4], ends[seg, 5]
        ga, gb = self.a[env] + grow_m, self.b[env] + grow_m
        c, s_ = self.cos[env], self.sin[env]
        ou, ov = unit_frame(x0 - self.cx[env], y0 - self.cy[env], c, s_, ga, gb)
        eu, ev = unit_frame(x1 - self.cx[env], y1 - self.cy[env], c, s_, ga, gb)
        du, dv = eu - ou, ev - ov
        qa = du * du + dv * dv
        qb = 2.0 * (ou * du + ov * dv)
        qc = ou * ou + ov * ov - 1.0
        with np.errstate(divide="ignore", invalid="ignore"):
            disc = qb * qb - 4.0 * qa * qc
            root = np.sqrt(np.maximum(disc, 0.0))
            moving = qa >= 1e-18
            t_in = np.where(moving, (-qb - root) / (2.0 * qa), np.where(qc < 0, -np.inf, np.inf))
            t_out = np.where(moving, (-qb + root) / (2.0 * qa), np.where(qc < 0, np.inf, -np.inf))
            t_in = np.where(moving & (disc <= 0), np.inf, t_in)
            t_out = np.where(moving & (disc <= 0), -np.inf, t_out)
            top = self.top[env] + grow_top_m
            dz = z1 - z0
            sloped = np.abs(dz) > 1e-12
            tz = (top - z0) / np.where(sloped, dz, 1.0)
            level_below = np.where(z0 < top, -np.inf, np.inf)
            below_lo = np.where(sloped, np.where(dz > 0, -np.inf, tz), level_below)
            below_hi = np.where(sloped, np.where(dz > 0, tz, np.inf), -level_below)
        lo = np.maximum(np.maximum(t_in, below_lo), 0.0)
        hi = np.minimum(np.minimum(t_out, below_hi), 1.0)
        return lo, hi

    def points_inside(self, points: FloatArray, grow_m: float, grow_top_m: float) -> np.ndarray:
        """For each 3D point ((N, 3) array), whether an envelope (grown) contains it: the
        vectorised `containing`."""
        inside = np.zeros(len(points), dtype=bool)
        if len(self.envelopes) == 0 or len(points) == 0:
            return inside
        reach = grow_m + 1e-6
        probes = shapely.box(
            points[:, 0] - reach, points[:, 1] - reach, points[:, 0] + reach, points[:, 1] + reach
        )
        tree, members = self._tree_above(float(np.min(points[:, 2])) - grow_top_m)
        pt, found = tree.query(probes)
        env = members[found]
        u, v = unit_frame(
            points[pt, 0] - self.cx[env],
            points[pt, 1] - self.cy[env],
            self.cos[env],
            self.sin[env],
            self.a[env] + grow_m,
            self.b[env] + grow_m,
        )
        held = (u * u + v * v < 1.0) & (points[pt, 2] < self.top[env] + grow_top_m)
        inside[pt[held]] = True
        return inside

    def first_point_conflict(
        self, samples: FloatArray, grow_m: float, grow_top_m: float, skip: Iterable[int] = ()
    ) -> tuple[int, int] | None:
        """(sample index, envelope) of the first sample inside a grown envelope, or None.

        The broad phase pairs each sample with the envelopes whose box is near it, so the
        narrow phase only evaluates (sample, envelope) pairs that can conflict."""
        if len(self.envelopes) == 0 or len(samples) == 0:
            return None
        points = shapely.points(samples[:, 0], samples[:, 1])
        sample_idx, env_idx = self._tree.query(points, predicate="dwithin", distance=grow_m + 1e-6)
        if len(sample_idx) == 0:
            return None
        skipped = set(skip)
        if skipped:
            keep = np.array([int(e) not in skipped for e in env_idx], dtype=bool)
            sample_idx, env_idx = sample_idx[keep], env_idx[keep]
        u, v = unit_frame(
            samples[sample_idx, 0] - self.cx[env_idx],
            samples[sample_idx, 1] - self.cy[env_idx],
            self.cos[env_idx],
            self.sin[env_idx],
            self.a[env_idx] + grow_m,
            self.b[env_idx] + grow_m,
        )
        inside = (u * u + v * v < 1.0) & (samples[sample_idx, 2] < self.top[env_idx] + grow_top_m)
        if not inside.any():
            return None
        hits = np.flatnonzero(inside)
        first = hits[np.argmin(sample_idx[hits])]
        return int(sample_idx[first]), int(env_idx[first])

    def containing(self, point: Sequence[float], grow_m: float, grow_top_m: float) -> list[int]:
        """Envelopes (grown) that contain the 3D point."""
        if len(self.envelopes) == 0:
            return []
        x, y, z = float(point[0]), float(point[1]), float(point[2])
        if grow_m <= GRID_PAD_M:
            found = sorted(self._grid_above(z - grow_top_m).along(x, y, x, y))
        else:
            found = self._tree.query(
                shapely.Point(x, y), predicate="dwithin", distance=grow_m + 1e-6
            ).tolist()
        inside = []
        for i in found:
            if z >= self._top_list[i] + grow_top_m:
                continue
            u, v = unit_frame(
                x - self._cx_list[i],
                y - self._cy_list[i],
                self._cos_list[i],
                self._sin_list[i],
                self._a_list[i] + grow_m,
                self._b_list[i] + grow_m,
            )
            if u * u + v * v < 1.0:
                inside.append(i)
        return inside

    # -- exact zones for envelopes the planner has to start or end inside ---------------------
    def exact_zone(self, envelope: int, grow_m: float = 0.0) -> Polygon | MultiPolygon:
        """The part's footprint grown by r (and `grow_m`): the exact keep-out outline below
        the top. Built on first use in each thread and kept there, prepared for fast repeated
        tests: the calling thread's own, never shared with another."""
        zones: dict[tuple[int, float], Polygon | MultiPolygon] | None = getattr(
            self._exact, "zones", None
        )
        if zones is None:
            zones = {}
            self._exact.zones = zones
        key = (envelope, round(grow_m, 6))
        zone = zones.get(key)
        if zone is None:
            zone = self.parts[envelope].buffer(self.safety_distance_m + grow_m, quad_segs=8)
            shapely.prepare(zone)
            zones[key] = zone
        return zone

    def exact_samples_conflict(
        self, samples: FloatArray, envelopes: Iterable[int], grow_m: float
    ) -> tuple[int, int] | None:
        """First sample inside the exact zone (grown by `grow_m`) of one of `envelopes`."""
        best: tuple[int, int] | None = None
        for envelope in envelopes:
            below = samples[:, 2] < self.top[envelope] + grow_m
            if not below.any():
                continue
            zone = self.exact_zone(envelope, grow_m)
            inside = shapely.contains_xy(zone, samples[:, 0], samples[:, 1]) & below
            hits = np.flatnonzero(inside)
            if len(hits) and (best is None or hits[0] < best[0]):
                best = (int(hits[0]), envelope)
        return best

    def exact_segment_conflict(
        self, p0: Sequence[float], p1: Sequence[float], envelopes: Iterable[int], grow_m: float
    ) -> bool:
        """Whether the straight segment enters the exact zone (grown by `grow_m`) of one of
        `envelopes` below its top: one prepared intersection test per envelope."""
        z0, z1 = float(p0[2]), float(p1[2])
        for envelope in envelopes:
            top = float(self.top[envelope]) + grow_m
            if z0 >= top and z1 >= top:
                continue
            # The part of the segment below the top.
            t0, t1 = 0.0, 1.0
            if abs(z1 - z0) > 1e-12:
                tz = (top - z0) / (z1 - z0)
                t0, t1 = (0.0, min(1.0, tz)) if z1 > z0 else (max(0.0, tz), 1.0)
            a = (p0[0] + t0 * (p1[0] - p0[0]), p0[1] + t0 * (p1[1] - p0[1]))
            b = (p0[0] + t1 * (p1[0] - p0[0]), p0[1] + t1 * (p1[1] - p0[1]))
            piece = shapely.LineString([a, b]) if a != b else shapely.Point(a)
            if self.exact_zone(envelope, grow_m).intersects(piece):
                return True
        return False


class ObstacleIndex:
    """A city's buildings, ready for planning: built once, shared by many legs and threads.

    Safe to share: its layers and prisms are numpy arrays, plain tuples and STRtrees (built
    when made), read only; the footprints are never prepared (`core.airspace.prepared`), and
    the only prepared geometry, a layer's exact zones, is kept per thread."""

    def __init__(self, buildings: Sequence[Building]) -> None:
        self.buildings: tuple[Building, ...] = tuple(buildings)
        self.building_ids: tuple[str, ...] = tuple(b.id for b in self.buildings)
        self._layers: dict[float, EnvelopeLayer] = {}
        self._lock = threading.Lock()
        self._prisms: PrismSet | None = None
        self._footprints = [b.footprint for b in self.buildings]
        self._footprint_tree = shapely.STRtree(self._footprints)
        self._heights = np.array([b.height_m for b in self.buildings], dtype=float)

    def layer(self, safety_distance_m: float) -> EnvelopeLayer:
        """The envelope layer for a safety distance, built on first use and then cached."""
        key = round(float(safety_distance_m), 6)
        with self._lock:
            layer = self._layers.get(key)
            if layer is None:
                layer = EnvelopeLayer(self.buildings, key)
                self._layers[key] = layer
            return layer

    @property
    def prisms(self) -> PrismSet:
        """The real buildings as prisms, for the independent verifier."""
        with self._lock:
            if self._prisms is None:
                self._prisms = PrismSet(self.buildings)
            return self._prisms

    def clearance(self, point: Sequence[float], search_m: float) -> tuple[float, int | None]:
        """Exact distance (m) from a 3D point to the nearest prism, capped at `search_m`, and
        that building's index. Used to refuse starts and goals inside a safety zone."""
        x, y, z = float(point[0]), float(point[1]), float(point[2])
        probe = shapely.Point(x, y)
        found = self._footprint_tree.query(probe, predicate="dwithin", distance=search_m)
        best, nearest = search_m, None
        for i in found:
            dh = float(shapely.distance(probe, self._footprints[int(i)]))
            dv = max(0.0, z - float(self._heights[int(i)]))
            d = math.hypot(dh, dv)
            if d < best:
                best, nearest = d, int(i)
        return best, nearest


class _Grid:
    """A uniform grid over envelope boxes (centre +- semi-major, padded): the broad phase of
    scalar segment and point queries."""

    def __init__(
        self,
        members: np.ndarray,
        cx: FloatArray,
        cy: FloatArray,
        radius: FloatArray,
        cell_m: float,
        pad_m: float,
    ) -> None:
        self.cell = cell_m
        self.cells: dict[tuple[int, int], list[int]] = {}
        ids = members.tolist()
        for i, x, y, r in zip(
            ids, cx[members].tolist(), cy[members].tolist(), radius[members].tolist(), strict=True
        ):
            reach = r + pad_m
            for gx in range(math.floor((x - reach) / cell_m), math.floor((x + reach) / cell_m) + 1):
                for gy in range(
                    math.floor((y - reach) / cell_m), math.floor((y + reach) / cell_m) + 1
                ):
                    self.cells.setdefault((gx, gy), []).append(i)

    def along(self, x0: float, y0: float, x1: float, y1: float) -> set[int]:
        """Envelopes listed in every cell the segment passes through (Amanatides-Woo walk)."""
        cell = self.cell
        gx, gy = math.floor(x0 / cell), math.floor(y0 / cell)
        end_x, end_y = math.floor(x1 / cell), math.floor(y1 / cell)
        dx, dy = x1 - x0, y1 - y0
        step_x = 1 if dx > 0 else -1
        step_y = 1 if dy > 0 else -1
        t_delta_x = abs(cell / dx) if dx != 0 else math.inf
        t_delta_y = abs(cell / dy) if dy != 0 else math.inf
        next_x = (gx + (step_x > 0)) * cell
        next_y = (gy + (step_y > 0)) * cell
        t_max_x = (next_x - x0) / dx if dx != 0 else math.inf
        t_max_y = (next_y - y0) / dy if dy != 0 else math.inf
        found: set[int] = set()
        cells = self.cells
        for _ in range(100000):
            listed = cells.get((gx, gy))
            if listed:
                found.update(listed)
            if gx == end_x and gy == end_y:
                break
            if t_max_x < t_max_y:
                if t_max_x > 1.0:
                    break
                gx += step_x
                t_max_x += t_delta_x
            else:
                if t_max_y > 1.0:
                    break
                gy += step_y
                t_max_y += t_delta_y
        return found
