"""Restriction airspace for the planner: a set of `KeepOutVolume`s as a `KeepOut`, when each is
active, and the check that no returned path enters one.

A restriction (a no-fly polygon or circle between a floor and a ceiling, the part of an
altitude limit above its `max_altitude_m`) reaches the core as a `KeepOutVolume`, a prism in
local metres, with the interval in which it is active (`Restriction`). A leg keeps out of
every volume active at any moment of the window in which it is flown, widened by
`RESTRICTION_TIME_MARGIN_S` each way (a clock error, a late take-off).

The planner keeps `pad_m` (the safety distance: the position error that keeps it from a
building keeps it from airspace too) from a volume sideways, under its floor and over its
ceiling, on every flown sample; waypoints and straight segments keep `SEGMENT_EXTRA_M` more,
room for the Dubins turns that round their corners. The visibility-graph fallback routes
round a volume through the corners of its outline pushed out (`corners`).

Whether a returned path enters a volume at all (no pad: the volume itself) is judged by
`entered_volumes`, on the polyline through the samples, not only the samples.
"""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry import MultiPolygon, Polygon

from core.model import FloatArray, KeepOutVolume

Point2 = tuple[float, float]
Point3 = tuple[float, float, float]

RESTRICTION_TIME_MARGIN_S = 300.0
"""How much earlier and later than the window in which a leg is flown a restriction still
counts as active: five minutes of clock error, late take-off or a slow leg."""

SEGMENT_EXTRA_M = 2.0
"""How much farther than the samples' pad waypoints and straight segments keep from a volume:
a flown turn rounds a corner up to about this much inside the polyline."""

CORNER_REACH_M = 300.0
"""Volumes within this distance (or `CORNER_REACH_SHARE` of the leg's length, if more) of
the straight line give the visibility graph corners; the others are only checked."""
CORNER_REACH_SHARE = 0.3

_BOUNDARY_M = 1e-6
"""Slack of `entered_volumes`: a path touching a volume's face within rounding is outside."""


@dataclass(frozen=True)
class Restriction:
    """A keep-out volume and when it is active (seconds on the caller's clock, e.g. Unix
    time): from `active_from_s` to `active_until_s`, unbounded by default."""

    volume: KeepOutVolume
    active_from_s: float = -math.inf
    active_until_s: float = math.inf

    def __post_init__(self) -> None:
        if math.isnan(self.active_from_s) or math.isnan(self.active_until_s):
            raise ValueError(f"restriction {self.volume.id!r}: times must not be NaN")
        if self.active_until_s < self.active_from_s:
            raise ValueError(f"restriction {self.volume.id!r}: active_until_s before active_from_s")

    def active_during(
        self, begin_s: float, end_s: float, margin_s: float = RESTRICTION_TIME_MARGIN_S
    ) -> bool:
        """Whether it is active at any moment of [begin_s - margin_s, end_s + margin_s]."""
        return self.active_from_s <= end_s + margin_s and self.active_until_s >= begin_s - margin_s


def active_volumes(
    restrictions: Sequence[Restriction],
    begin_s: float,
    end_s: float,
    margin_s: float = RESTRICTION_TIME_MARGIN_S,
) -> tuple[KeepOutVolume, ...]:
    """The volumes active at any moment of the window (widened by `margin_s` each way)."""
    return tuple(r.volume for r in restrictions if r.active_during(begin_s, end_s, margin_s))


def _grown(footprint: Polygon | MultiPolygon, pad_m: float) -> Polygon | MultiPolygon:
    if pad_m <= 0:
        return footprint
    grown = footprint.buffer(pad_m, quad_segs=4)
    assert isinstance(grown, (Polygon, MultiPolygon))
    return grown


class _Prisms:
    """Volumes grown by one pad: footprints in an STRtree, floors and ceilings as arrays."""

    def __init__(self, volumes: Sequence[KeepOutVolume], pad_m: float) -> None:
        self.footprints = np.array([_grown(v.footprint, pad_m) for v in volumes], dtype=object)
        self.floor_m: FloatArray = np.array([v.floor_m - pad_m for v in volumes], dtype=float)
        self.ceiling_m: FloatArray = np.array([v.ceiling_m + pad_m for v in volumes], dtype=float)
        self.tree = shapely.STRtree(self.footprints)
        shapely.prepare(self.footprints)
        self._octagons: dict[float, tuple[FloatArray, NDArray[np.intp]]] = {}

    def points_inside(self, points: FloatArray) -> NDArray[np.intp]:
        """(point, volume) index pairs, shape (2, K), of points inside a grown volume."""
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        if not len(self.footprints) or not len(pts):
            return np.empty((2, 0), dtype=np.intp)
        pairs = self.tree.query(shapely.points(pts[:, :2]), predicate="intersects")
        z = pts[pairs[0], 2]
        inside = (z >= self.floor_m[pairs[1]]) & (z <= self.ceiling_m[pairs[1]])
        result: NDArray[np.intp] = pairs[:, inside]
        return result

    def segment_hits(self, p0: Sequence[float], p1: Sequence[float]) -> list[int]:
        """The grown volumes the straight segment enters (`segments_hit` of one segment)."""
        ends = np.concatenate([np.asarray(p0[:3], dtype=float), np.asarray(p1[:3], dtype=float)])
        _, volumes = self.segments_hit(ends[None, :])
        return sorted(int(i) for i in volumes)

    def segments_hit(self, ends: FloatArray) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        """(segment, volume) index pairs of the straight segments ((N, 6) rows x0, y0, z0,
        x1, y1, z1) that enter a grown volume, all in one bulk tree query and one vectorised
        narrow phase. z is linear along a segment, so it is in a volume's height band on one
        interval of its parameter; the segment enters the volume iff that piece of it enters
        the footprint."""
        rows = np.asarray(ends, dtype=float).reshape(-1, 6)
        empty = np.empty(0, dtype=np.intp)
        if not len(self.footprints) or not len(rows):
            return empty, empty
        a, b = rows[:, :3], rows[:, 3:]
        d = b[:, :2] - a[:, :2]
        lines = shapely.linestrings(np.stack([a[:, :2], b[:, :2]], axis=1))
        point = np.hypot(d[:, 0], d[:, 1]) < 1e-9
        lines[point] = shapely.points(a[point, :2])
        seg, vol = self.tree.query(lines, predicate="intersects")
        if not len(seg):
            return empty, empty
        z0, dz = a[seg, 2], b[seg, 2] - a[seg, 2]
        lo, hi = self.floor_m[vol], self.ceiling_m[vol]
        flat = np.abs(dz) < 1e-12
        in_band = (z0 >= lo) & (z0 <= hi)
        with np.errstate(invalid="ignore", divide="ignore"):
            safe = np.where(flat, 1.0, dz)
            ta, tb = (lo - z0) / safe, (hi - z0) / safe
        t0, t1 = np.minimum(ta, tb), np.maximum(ta, tb)
        t0, t1 = np.where(t1 < 0.0, 1.0, t0), np.where(t0 > 1.0, 0.0, t1)
        t0 = np.where(flat, np.where(in_band, 0.0, 1.0), t0)
        t1 = np.where(flat, np.where(in_band, 1.0, 0.0), t1)
        t0, t1 = np.clip(t0, 0.0, 1.0), np.clip(t1, 0.0, 1.0)
        band = t1 >= t0
        if not band.any():
            return empty, empty
        seg, vol, t0, t1 = seg[band], vol[band], t0[band], t1[band]
        ends0 = a[seg, :2] + t0[:, None] * d[seg]
        ends1 = a[seg, :2] + t1[:, None] * d[seg]
        pieces = shapely.linestrings(np.stack([ends0, ends1], axis=1))
        # A piece of zero length (a vertical segment, or a band touched at one height) is a
        # point for the predicate.
        short = np.hypot(*(ends1 - ends0).T) < 1e-9
        pieces[short] = shapely.points(ends0[short])
        hit = shapely.intersects(self.footprints[vol], pieces)
        return seg[hit], vol[hit]

    def octagons(self, margin_m: float) -> tuple[FloatArray, NDArray[np.intp]]:
        """The `_octagon` vertices round every part of every grown footprint pushed out by
        `margin_m` ((M, 2)), and the volume each is round: made once per margin (the corners
        of a leg's graph and of its waypoint search are asked for again and again)."""
        found = self._octagons.get(margin_m)
        if found is None:
            xy: list[FloatArray] = []
            owner: list[int] = []
            for i, footprint in enumerate(self.footprints.tolist()):
                for part in shapely.get_parts(footprint).tolist():
                    xy.append(_octagon(part, margin_m))
                    owner.extend([i] * len(_OCTAGON))
            found = (
                np.vstack(xy) if xy else np.zeros((0, 2)),
                np.asarray(owner, dtype=np.intp),
            )
            self._octagons[margin_m] = found
        return found


@functools.lru_cache(maxsize=16)
def _prisms(volumes: tuple[KeepOutVolume, ...], pad_m: float) -> _Prisms:
    """The grown volumes of one set, built once: a plan's legs, and a benchmark's, share
    them (growing and indexing a hundred outlines costs more than checking a leg)."""
    return _Prisms(volumes, pad_m)


class VolumeKeepOut:
    """A set of keep-out volumes as the checker's `KeepOut` (`core.airspace.checker`):
    samples keep `pad_m` from every volume, waypoints and segments `pad_m +
    SEGMENT_EXTRA_M`. Built once per leg (an STRtree over the footprints); `for_leg` names the
    leg, so that only the volumes near it give the visibility graph corners."""

    def __init__(
        self,
        volumes: Sequence[KeepOutVolume],
        pad_m: float,
        leg: tuple[Point2, Point2] | None = None,
    ) -> None:
        if not (math.isfinite(pad_m) and pad_m >= 0):
            raise ValueError(f"pad_m must be finite and >= 0, got {pad_m!r}")
        self.volumes = tuple(volumes)
        self.pad_m = pad_m
        self._samples = _prisms(self.volumes, pad_m)
        self._segments = _prisms(self.volumes, pad_m + SEGMENT_EXTRA_M)
        self._corner_mask = np.zeros(len(self.volumes), dtype=bool)
        self._corner_mask[self._near(leg)] = True

    def _near(self, leg: tuple[Point2, Point2] | None) -> list[int]:
        if leg is None:
            return list(range(len(self.volumes)))
        (sx, sy), (gx, gy) = leg
        reach = max(CORNER_REACH_M, CORNER_REACH_SHARE * math.hypot(gx - sx, gy - sy))
        line = shapely.linestrings([(sx, sy), (gx, gy)]) if (sx, sy) != (gx, gy) else None
        near = self._segments.tree.query(
            line if line is not None else shapely.points(sx, sy),
            predicate="dwithin",
            distance=reach,
        )
        return sorted(int(i) for i in near)

    # -- the KeepOut protocol ----------------------------------------------------------------
    def point_clear(self, point: Point3) -> bool:
        return bool(self.points_clear(np.asarray([point], dtype=float))[0])

    def segment_clear(self, p0: Point3, p1: Point3) -> bool:
        return bool(self.segments_clear(np.asarray([[*p0, *p1]], dtype=float))[0])

    def samples_clear(self, samples: FloatArray) -> bool:
        return int(self._samples.points_inside(samples).shape[1]) == 0

    def points_clear(self, points: FloatArray) -> NDArray[np.bool_]:
        """`point_clear` of many waypoints ((N, 3)) in one bulk query."""
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        clear = np.ones(len(pts), dtype=bool)
        clear[self._segments.points_inside(pts)[0]] = False
        return clear

    def segments_clear(self, ends: FloatArray) -> NDArray[np.bool_]:
        """`segment_clear` of many segments ((N, 6) rows x0, y0, z0, x1, y1, z1) in one bulk
        query: what a visibility graph checks its edges with."""
        rows = np.asarray(ends, dtype=float).reshape(-1, 6)
        clear = np.ones(len(rows), dtype=bool)
        clear[self._segments.segments_hit(rows)[0]] = False
        return clear

    def corners(self, altitude_m: float, margin_m: float) -> Sequence[Point2]:
        """The vertices of the outline of every volume near the leg standing at `altitude_m`
        (with the segments' pad), pushed out by `margin_m` with mitred joins: just outside
        each convex corner."""
        prisms = self._segments
        xy, owner = prisms.octagons(margin_m)
        standing = (prisms.floor_m[owner] <= altitude_m) & (altitude_m <= prisms.ceiling_m[owner])
        chosen = xy[standing & self._corner_mask[owner]]
        return [(float(x), float(y)) for x, y in chosen.tolist()]

    # -- what the leg was kept out of, for the answer ----------------------------------------
    def crossed_by(self, points: Sequence[Sequence[float]]) -> list[str]:
        """Ids of the volumes (with the samples' pad) the polyline enters: asked of the
        straight way, the restrictions a leg had to avoid."""
        hit: set[int] = set()
        for a, b in itertools.pairwise(points):
            hit.update(self._samples.segment_hits(a, b))
        return [self.volumes[i].id for i in sorted(hit)]


_OCTAGON = np.array(
    [(math.cos(k * math.pi / 4), math.sin(k * math.pi / 4)) for k in range(8)], dtype=float
)


def _octagon(part: Polygon, margin_m: float) -> FloatArray:
    """The vertices ((8, 2)) of the octagon whose sides are the outline's support lines in
    eight directions pushed out by `margin_m`: it holds the outline grown by `margin_m`, and
    each vertex lies at least `margin_m` from the outline (on two of those lines). Eight nodes
    round a volume, whatever its vertex count (a circle has 32)."""
    xy = shapely.get_coordinates(part.exterior)
    support = (xy @ _OCTAGON.T).max(axis=0) + margin_m
    n1, n2 = _OCTAGON, np.roll(_OCTAGON, -1, axis=0)
    s1, s2 = support, np.roll(support, -1)
    # The meeting point of n1 . v = s1 and n2 . v = s2 (Cramer's rule).
    det = n1[:, 0] * n2[:, 1] - n1[:, 1] * n2[:, 0]
    x = (s1 * n2[:, 1] - s2 * n1[:, 1]) / det
    y = (n1[:, 0] * s2 - n2[:, 0] * s1) / det
    result: FloatArray = np.column_stack([x, y])
    return result


def entered_volumes(samples: FloatArray, volumes: Sequence[KeepOutVolume]) -> list[str]:
    """Ids of the volumes the polyline through `samples` ((N, 3)) enters (their own prisms,
    no pad; touching a face within rounding is not entering): the check every returned path
    must pass.

    Independent of `VolumeKeepOut`'s predicates: per volume, the chords' parameter interval in
    the height band is intersected with the footprint exactly (shapely on the pieces)."""
    points = np.asarray(samples, dtype=float).reshape(-1, 3)
    if not volumes or not len(points):
        return []
    a = points[:-1] if len(points) > 1 else points
    b = points[1:] if len(points) > 1 else points
    track = shapely.linestrings(points[:, :2]) if len(points) > 1 else shapely.points(points[0, :2])
    near = shapely.intersects(np.array([v.footprint for v in volumes], dtype=object), track)
    entered: list[str] = []
    for volume in (v for v, hit in zip(volumes, near.tolist(), strict=True) if hit):
        # A floor on the ground holds the ground: a sample at z = 0 inside is inside.
        lo = volume.floor_m + _BOUNDARY_M if volume.floor_m > 0 else -math.inf
        hi = volume.ceiling_m - _BOUNDARY_M
        dz = b[:, 2] - a[:, 2]
        flat = np.abs(dz) < 1e-12
        safe_dz = np.where(flat, 1.0, dz)
        ta, tb = (lo - a[:, 2]) / safe_dz, (hi - a[:, 2]) / safe_dz
        in_band = (a[:, 2] >= lo) & (a[:, 2] <= hi)
        # The parameter interval in the band; one wholly outside [0, 1] is made empty.
        lo_t, hi_t = np.minimum(ta, tb), np.maximum(ta, tb)
        outside = (hi_t < 0.0) | (lo_t > 1.0)
        t0 = np.where(flat, np.where(in_band, 0.0, 1.0), np.where(outside, 1.0, lo_t))
        t1 = np.where(flat, np.where(in_band, 1.0, 0.0), np.where(outside, 0.0, hi_t))
        t0, t1 = np.clip(t0, 0.0, 1.0), np.clip(t1, 0.0, 1.0)
        band = np.flatnonzero(t1 >= t0)
        if not len(band):
            continue
        d = b[band, :2] - a[band, :2]
        ends0 = a[band, :2] + t0[band, None] * d
        ends1 = a[band, :2] + t1[band, None] * d
        pieces = shapely.linestrings(np.stack([ends0, ends1], axis=1))
        short = np.hypot(*(ends1 - ends0).T) < 1e-9
        pieces[short] = shapely.points(ends0[short])
        inner = volume.footprint.buffer(-_BOUNDARY_M)
        if not inner.is_empty and bool(np.any(shapely.intersects(inner, pieces))):
            entered.append(volume.id)
    return entered


def volume_holding(
    x_m: float, y_m: float, volumes: Sequence[KeepOutVolume], pad_m: float = 0.0
) -> str | None:
    """The id of the first volume (grown by `pad_m`) holding the ground point, or None: a
    stop, a start or a goal there cannot be flown from or to."""
    point = shapely.Point(x_m, y_m)
    for volume in volumes:
        if volume.floor_m - pad_m <= 0.0 and volume.footprint.distance(point) <= pad_m:
            return volume.id
    return None
