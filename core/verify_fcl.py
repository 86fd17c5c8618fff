"""The second, independent check of a flown path, on a different engine: python-fcl.

`core.verify` measures clearances with shapely's 2D distances and a certified bound along the
polyline. This module shares none of that code: it builds every obstacle as solid FCL collision
objects and the flown polyline as the swept volume of a ball of radius r (the safety
distance), one capsule per straight run, and asks FCL's GJK whether any capsule meets any
obstacle. A path is clear when no capsule does, which is the same rule as the shapely verifier's
"clearance >= r" stated as geometry: a mistake in either engine's geometry shows up as a
disagreement, and every path leaving the core passes both.

Obstacles, as convex pieces (FCL's `Convex` is judged through its support function, so a
non-convex shape given as one `Convex` would be judged by its hull: an L-shaped block would
swallow the air in its notch):
- a building's footprint, each polygon of it, is one convex prism when it is convex and has no
  holes, else the constrained Delaunay triangulation of the polygon (holes honoured), each
  triangle a prism; the pieces' union is exactly the footprint;
- a building stands from the ground (or from its floor `min_height_m`, a bridge) to `height_m`;
- a keep-out volume from `floor_m` to `ceiling_m`, an unlimited ceiling capped at
  `CEILING_CAP_M` (far above anything a leg may fly: its tube's top is lower).

Solid pieces, not a triangle mesh: FCL tests a `BVHModel` mesh's surface only, so a path wholly
inside a large building would meet no triangle and pass.

The flown path: consecutive samples on one straight line (the straight parts of a Dubins path)
are merged into one capsule when every dropped sample lies within `MERGE_TOLERANCE_M` of the
merged segment, and the capsule's radius is r less `CONTACT_TOLERANCE_M` (so that a path
touching the tube's boundary exactly, which the shapely verifier passes, is not a contact for
FCL's tolerances); both tolerances are micrometres, far below the planner's margins.

A city's scene (`FclScene`, one per `PrismSet`, made on first use and kept: `fcl_scene_for`)
works in two FCL stages, each a `DynamicAABBTreeCollisionManager` broad phase and FCL's narrow
phase: an `fcl.Box` round each building (9,213 in Marunouchi, made in a fraction of a second),
then the convex pieces of just the buildings whose box the path's capsules meet, built on first
need and kept (a city's 46,000 pieces would take seconds to make up front, most never near a
path). Its queries run under a lock, as FCL managers are not made to be shared by threads. The
capsules and the volumes (which change leg by leg with the time they are active) go in
managers of their own, made per call.
"""

from __future__ import annotations

import functools
import itertools
import math
import threading
import weakref
from collections.abc import Sequence
from dataclasses import dataclass

import fcl
import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry import MultiPolygon, Polygon

from core.model import MAX_ALTITUDE_M, FloatArray, KeepOutVolume, check_deadline
from core.verify import PrismSet

IntArray = NDArray[np.int64]

CEILING_CAP_M = 4.0 * MAX_ALTITUDE_M
"""An unlimited ceiling becomes this finite altitude (m): FCL has no unbounded convex shape,
and no tube of a leg (at most `MAX_ALTITUDE_M` plus a safety distance of at most 100 m) reaches
it."""

GROUND_FLOOR_M = -200.0
"""Where a prism standing on the ground starts (m): below the tube of any path that stays
above the ground (a safety distance is at most 100 m), so that, as for the shapely verifier,
nothing under the ground is free."""

CONTACT_TOLERANCE_M = 1e-6
"""The capsules' radius is the safety distance less this, for FCL's numerical tolerance."""

MERGE_TOLERANCE_M = 1e-6
"""A sample closer than this to the straight segment through its neighbours' run is merged."""

UNNAMED = "?"
"""The obstacle id reported for a collision FCL found but did not name."""

_SAME_DIRECTION = 1e-9
"""Steps whose unit directions differ by less than this (sine of the angle) are one run."""

_CONVEX_AREA_SLACK = 1e-9
"""A polygon whose hull is larger than its area by more than this share is not convex."""


@dataclass(frozen=True)
class FclReport:
    """What the FCL check found: the obstacle a capsule of the path meets (None: the path is
    clear), and whether it is a keep-out volume (else a building)."""

    obstacle_id: str | None
    is_volume: bool = False

    @property
    def clear(self) -> bool:
        return self.obstacle_id is None


class FclScene:
    """The prisms of one `PrismSet` (a city's buildings, with their floors) for FCL, in two
    stages, each an AABB-tree broad phase and FCL's narrow phase: a box round each prism (cheap
    to make for a whole city), then the solid convex pieces of the prisms whose box a path
    meets, built on first need and kept. Queried under a lock (an FCL manager is not made to be
    shared by threads). Only the set's footprints, floors, tops and ids are read: none of the
    shapely verifier's geometry."""

    def __init__(self, prisms: PrismSet) -> None:
        self._footprints = prisms.footprints
        self._floors_m = prisms.floors_m.tolist()
        self._tops_m = prisms.heights_m.tolist()
        self._ids = prisms.ids
        self._box_owner: dict[int, int] = {}
        boxes = []
        for k, (min_x, min_y, max_x, max_y) in enumerate(prisms.bounds.tolist()):
            low, high = _vertical_extent(self._floors_m[k], self._tops_m[k])
            geometry = fcl.Box(max_x - min_x, max_y - min_y, high - low)
            centre = np.array([0.5 * (min_x + max_x), 0.5 * (min_y + max_y), 0.5 * (low + high)])
            boxes.append(fcl.CollisionObject(geometry, fcl.Transform(centre)))
            self._box_owner[id(geometry)] = k
        self._box_objects = boxes
        self._boxes = _manager(boxes)
        self._pieces: dict[int, list[fcl.CollisionObject]] = {}
        self._piece_owner: dict[int, str] = {}
        self._lock = threading.Lock()

    def __len__(self) -> int:
        """The number of convex pieces built so far."""
        return sum(len(pieces) for pieces in self._pieces.values())

    def contact(self, capsules: fcl.DynamicAABBTreeCollisionManager) -> str | None:
        """The id of a prism one of `capsules` meets, or None."""
        if not self._ids:
            return None
        with self._lock:
            touching = _Touching(self._box_owner)
            self._boxes.collide(capsules, touching.data, touching)
            if not touching.found:
                return None
            self._build(sorted(touching.found - self._pieces.keys()))
            near = [piece for k in sorted(touching.found) for piece in self._pieces[k]]
            return _contact(_manager(near), capsules, self._piece_owner)

    def build_all(self) -> None:
        """Build every building's pieces now (a benchmark's or a warm-up's choice)."""
        with self._lock:
            self._build([k for k in range(len(self._ids)) if k not in self._pieces])

    def _build(self, indices: list[int]) -> None:
        """The convex pieces of the prisms at `indices`."""
        if not indices:
            return
        pieces = _prism_pieces(
            list(self._footprints[indices]),
            [self._floors_m[k] for k in indices],
            [self._tops_m[k] for k in indices],
        )
        for k in indices:
            self._pieces[k] = []
        for position, geometry, piece in pieces:
            k = indices[position]
            self._pieces[k].append(piece)
            self._piece_owner[id(geometry)] = self._ids[k]


_SCENES: weakref.WeakKeyDictionary[PrismSet, FclScene] = weakref.WeakKeyDictionary()
_SCENES_LOCK = threading.Lock()


def fcl_scene_for(prisms: PrismSet) -> FclScene:
    """The FCL scene of `prisms`, built on first use and kept as long as `prisms` (an
    `ObstacleIndex` keeps its `PrismSet` for its life, so a city's scene is built once)."""
    with _SCENES_LOCK:
        scene = _SCENES.get(prisms)
        if scene is None:
            scene = FclScene(prisms)
            _SCENES[prisms] = scene
        return scene


def fcl_check(
    samples: FloatArray,
    prisms: PrismSet,
    radius_m: float,
    volumes: Sequence[KeepOutVolume] = (),
) -> FclReport:
    """Whether the tube of radius `radius_m` (the safety distance) round the polyline through
    `samples` ((N, 3), N >= 1) meets a building of `prisms` or one of the keep-out `volumes`.
    Buildings are judged first."""
    points = np.asarray(samples, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
        raise ValueError(f"samples must have shape (N, 3) with N >= 1, got {points.shape}")
    if not np.isfinite(points).all():
        raise ValueError("samples must be finite")
    if not (math.isfinite(radius_m) and radius_m > CONTACT_TOLERANCE_M):
        raise ValueError(f"radius_m must be finite and > {CONTACT_TOLERANCE_M}")
    capsules = _manager(swept_capsules(points, radius_m - CONTACT_TOLERANCE_M))
    hit = fcl_scene_for(prisms).contact(capsules)
    if hit is not None:
        return FclReport(hit)
    if volumes:
        pieces = _prism_pieces(
            [v.footprint for v in volumes],
            [v.floor_m for v in volumes],
            [v.ceiling_m for v in volumes],
        )
        owner = {id(geometry): volumes[k].id for k, geometry, _piece in pieces}
        hit = _contact(_manager([piece for _k, _g, piece in pieces]), capsules, owner)
        if hit is not None:
            return FclReport(hit, is_volume=True)
    return FclReport(None)


WINDOW_SAMPLES = 4096
"""Samples `fcl_violations` checks at once, the deadline checked before each window: a long
helix sampled finely is one capsule per step, and all of them at once cost seconds and tens
of megabytes."""


def fcl_violations(
    samples: FloatArray,
    prisms: PrismSet,
    radius_m: float,
    volumes: Sequence[KeepOutVolume] = (),
    *,
    deadline: float = math.inf,
) -> list[str]:
    """`fcl_check` in the words of `core.verify.violations`: empty when the path is clear.

    Checked window by window (each shares its first sample with the previous one's last, so
    the tubes cover the polyline's), raising `PlanningTimeoutError` once past `deadline`."""
    points = np.asarray(samples, dtype=float)
    report = FclReport(None)
    for first in range(0, max(len(points) - 1, 1), WINDOW_SAMPLES):
        check_deadline(deadline, "checking the path with FCL")
        report = fcl_check(points[first : first + WINDOW_SAMPLES + 1], prisms, radius_m, volumes)
        if not report.clear:
            break
    if report.clear:
        return []
    kind = "keep-out volume" if report.is_volume else "building"
    return [
        f"the FCL check finds the path within the safety distance {radius_m} m of "
        f"{kind} {report.obstacle_id!r}"
    ]


_STILL_M = 1e-9
"""Steps shorter than this are no movement: FCL's narrow phase misjudges a capsule whose length
is denormal (a ball on a building's corner, swept 1e-298 m upwards, was found clear)."""


def swept_capsules(points: FloatArray, radius_m: float) -> list[fcl.CollisionObject]:
    """The swept volume of a ball of `radius_m` along the polyline: one capsule per straight
    run of samples (a sphere for a path that does not move)."""
    vertices = _straight_runs(points)
    if len(vertices) == 1:
        return [fcl.CollisionObject(fcl.Sphere(radius_m), fcl.Transform(vertices[0]))]
    objects = []
    for a, b in itertools.pairwise(vertices):
        step = b - a
        length = float(np.linalg.norm(step))
        if length < _STILL_M:
            objects.append(fcl.CollisionObject(fcl.Sphere(radius_m), fcl.Transform(a)))
            continue
        d = step / length
        # The rotation taking +z (the capsule's axis) to d: the quaternion (1 + d.z, z x d).
        if d[2] < -1.0 + 1e-12:
            quaternion = np.array([0.0, 1.0, 0.0, 0.0])
        else:
            quaternion = np.array([1.0 + d[2], -d[1], d[0], 0.0])
            quaternion /= np.linalg.norm(quaternion)
        transform = fcl.Transform(quaternion, 0.5 * (a + b))
        objects.append(fcl.CollisionObject(fcl.Capsule(radius_m, length), transform))
    return objects


def _straight_runs(points: FloatArray) -> FloatArray:
    """The samples that end straight runs. Consecutive steps in the same direction (to
    `_SAME_DIRECTION`) form a run; a run is merged into one segment only if every sample in it
    lies within `MERGE_TOLERANCE_M` of that segment (else all its samples are kept), so the
    tube round the kept polyline holds the tube round the samples' to that tolerance."""
    moved = np.flatnonzero(
        np.concatenate(([True], np.linalg.norm(np.diff(points, axis=0), axis=1) >= _STILL_M))
    )
    if moved[-1] != len(points) - 1:  # the end itself, within _STILL_M of the last kept
        moved = np.append(moved, len(points) - 1) if len(moved) == 1 else moved
        moved[-1] = len(points) - 1
    points = points[moved]
    if len(points) <= 2:
        return points
    steps = np.diff(points, axis=0)
    unit = steps / np.linalg.norm(steps, axis=1)[:, None]
    turn = np.linalg.norm(np.cross(unit[1:], unit[:-1]), axis=1)
    same = (turn < _SAME_DIRECTION) & (np.einsum("ij,ij->i", unit[1:], unit[:-1]) > 0.0)
    kept = np.concatenate(([0], np.flatnonzero(~same) + 1, [len(points) - 1]))
    # Each sample's run and its distance to the run's segment.
    run = np.searchsorted(kept, np.arange(len(points)), side="right") - 1
    run = np.minimum(run, len(kept) - 2)
    a, b = points[kept[run]], points[kept[run + 1]]
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", points - a, ab) / np.einsum("ij,ij->i", ab, ab), 0.0, 1.0)
    offset = np.linalg.norm(points - (a + t[:, None] * ab), axis=1)
    loose = np.unique(run[offset > MERGE_TOLERANCE_M])
    if len(loose):
        inside = np.isin(run, loose)
        kept = np.union1d(kept, np.flatnonzero(inside))
    result: FloatArray = points[kept]
    return result


def _manager(objects: list[fcl.CollisionObject]) -> fcl.DynamicAABBTreeCollisionManager:
    manager = fcl.DynamicAABBTreeCollisionManager()
    manager.registerObjects(objects)
    manager.setup()
    return manager


class _Touching:
    """A broad-phase callback that runs the narrow phase, with contacts, on every candidate
    pair and collects the boxes met (by the index their geometry maps to)."""

    def __init__(self, owner: dict[int, int]) -> None:
        self.owner = owner
        self.found: set[int] = set()
        self.data = fcl.CollisionData(fcl.CollisionRequest(num_max_contacts=1, enable_contact=True))

    def __call__(self, o1: fcl.CollisionObject, o2: fcl.CollisionObject, _data: object) -> bool:
        result = fcl.CollisionResult()
        fcl.collide(o1, o2, self.data.request, result)
        for contact in result.contacts:
            for geometry in (contact.o1, contact.o2):
                k = self.owner.get(id(geometry))
                if k is not None:
                    self.found.add(k)
        return False


class _FirstContact:
    """A broad-phase callback that runs the narrow phase on each candidate pair and stops at
    the first collision."""

    def __init__(self, with_contact: bool) -> None:
        self.data = fcl.CollisionData(
            fcl.CollisionRequest(num_max_contacts=1, enable_contact=with_contact)
        )

    def __call__(self, o1: fcl.CollisionObject, o2: fcl.CollisionObject, _data: object) -> bool:
        data = self.data
        if not data.done:
            fcl.collide(o1, o2, data.request, data.result)
            data.done = bool(data.result.is_collision)
        return bool(data.done)


def _contact(
    obstacles: fcl.DynamicAABBTreeCollisionManager,
    capsules: fcl.DynamicAABBTreeCollisionManager,
    owner: dict[int, str],
) -> str | None:
    """The id of an obstacle some capsule meets, or None. The common answer (clear) is found
    without contact points; only a collision is run again with them, to name the obstacle
    (`UNNAMED` should the second run name none: still a collision, never a pass)."""
    first = _FirstContact(with_contact=False)
    obstacles.collide(capsules, first.data, first)
    if not first.data.result.is_collision:
        return None
    named = _FirstContact(with_contact=True)
    obstacles.collide(capsules, named.data, named)
    for contact in named.data.result.contacts:
        for geometry in (contact.o1, contact.o2):
            if id(geometry) in owner:
                return owner[id(geometry)]
    return UNNAMED


def _convex_pieces(
    footprints: Sequence[Polygon | MultiPolygon],
) -> tuple[list[FloatArray], IntArray]:
    """Every footprint as convex polygons whose union it is, each a (k, 2) counter-clockwise
    vertex array without the closing vertex, and the footprint each belongs to: a convex
    polygon without holes as itself, any other as its constrained Delaunay triangles (holes
    honoured, no new vertices). Vectorised over the whole city."""
    array = np.empty(len(footprints), dtype=object)
    array[:] = list(footprints)
    polygons, owner = shapely.get_parts(array, return_index=True)
    hull_area = shapely.area(shapely.convex_hull(polygons))
    convex = (shapely.get_num_interior_rings(polygons) == 0) & (
        hull_area - shapely.area(polygons) <= _CONVEX_AREA_SLACK * np.maximum(hull_area, 1.0)
    )
    rings = shapely.get_exterior_ring(shapely.orient_polygons(polygons[convex]))
    coordinates, ring = shapely.get_coordinates(rings, return_index=True)
    ends = np.cumsum(np.bincount(ring, minlength=len(rings)))
    pieces = [
        coordinates[start : end - 1]
        for start, end in zip(ends - np.diff(ends, prepend=0), ends, strict=True)
    ]
    triangulations = shapely.constrained_delaunay_triangles(polygons[~convex])
    triangles, triangulation = shapely.get_parts(triangulations, return_index=True)
    corners = shapely.get_coordinates(triangles).reshape(-1, 4, 2)[:, :3]
    edge_a, edge_b = corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]
    twice_area = edge_a[:, 0] * edge_b[:, 1] - edge_a[:, 1] * edge_b[:, 0]
    corners[twice_area < 0] = corners[twice_area < 0][:, ::-1]
    solid = twice_area != 0.0
    pieces += list(corners[solid])
    owners = np.concatenate((owner[convex], owner[~convex][triangulation[solid]]))
    return pieces, owners


def _prism_geometry(
    outline: FloatArray, floor_m: float, top_m: float
) -> tuple[fcl.Convex, fcl.Transform]:
    """A solid convex prism over a convex counter-clockwise outline, from `floor_m` to `top_m`:
    its vertices about its own centre (GJK is better conditioned near the origin) and the
    transform placing it."""
    n = len(outline)
    centre_xy = outline.mean(axis=0)
    centre = np.array([centre_xy[0], centre_xy[1], 0.5 * (floor_m + top_m)])
    half = 0.5 * (top_m - floor_m)
    vertices = np.empty((2 * n, 3))
    vertices[:n, :2] = outline - centre_xy
    vertices[n:, :2] = vertices[:n, :2]
    vertices[:n, 2], vertices[n:, 2] = -half, half
    return fcl.Convex(vertices, n + 2, _prism_faces(n)), fcl.Transform(centre)


@functools.cache
def _prism_faces(n: int) -> tuple[int, ...]:
    """FCL's face list of a prism over n vertices (bottom 0..n-1, top n..2n-1): the bottom and
    the top, then n side quads, each counter-clockwise seen from outside."""
    faces: list[int] = [n, *range(n - 1, -1, -1), n, *range(n, 2 * n)]
    for i in range(n):
        j = (i + 1) % n
        faces += [4, i, j, n + j, n + i]
    return tuple(faces)


def _vertical_extent(floor_m: float, top_m: float) -> tuple[float, float]:
    """A prism's floor and top for FCL: a prism on the ground reaches `GROUND_FLOOR_M`, an
    unlimited ceiling is capped at `CEILING_CAP_M`."""
    return (floor_m if floor_m > 0 else GROUND_FLOOR_M), min(top_m, CEILING_CAP_M)


def _prism_pieces(
    footprints: Sequence[Polygon | MultiPolygon],
    floors_m: Sequence[float],
    tops_m: Sequence[float],
) -> list[tuple[int, fcl.Convex, fcl.CollisionObject]]:
    """The solid convex pieces of prisms: (which prism, its geometry, the collision object).
    The geometry names the piece in FCL's contacts (by `id()`; the object keeps it alive)."""
    if not len(footprints):
        return []
    extents = [_vertical_extent(f, t) for f, t in zip(floors_m, tops_m, strict=True)]
    outlines, owners = _convex_pieces(footprints)
    pieces = []
    for outline, k in zip(outlines, owners.tolist(), strict=True):
        geometry, transform = _prism_geometry(outline, *extents[k])
        pieces.append((k, geometry, fcl.CollisionObject(geometry, transform)))
    return pieces
