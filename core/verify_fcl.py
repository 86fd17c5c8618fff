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

The buildings' pieces sit in one `DynamicAABBTreeCollisionManager` per `PrismSet`, built on
first use and kept (`fcl_scene_for`); its queries run under a lock, as FCL managers are not made
to be shared by threads. The capsules and the volumes (which change leg by leg with the time
they are active) go in managers of their own, made per call.
"""

from __future__ import annotations

import itertools
import math
import threading
import weakref
from collections.abc import Sequence
from dataclasses import dataclass

import fcl
import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon

from core.model import MAX_ALTITUDE_M, Building, FloatArray, KeepOutVolume
from core.verify import PrismSet

CEILING_CAP_M = 4.0 * MAX_ALTITUDE_M
"""An unlimited ceiling becomes this finite altitude (m): FCL has no unbounded convex shape,
and no tube of a leg (at most `MAX_ALTITUDE_M` plus a safety distance of at most 100 m) reaches
it."""

GROUND_FLOOR_M = -CEILING_CAP_M
"""Where a prism standing on the ground starts (m): below any sample, so that, as for the
shapely verifier, nothing under the ground is free."""

CONTACT_TOLERANCE_M = 1e-6
"""The capsules' radius is the safety distance less this, for FCL's numerical tolerance."""

MERGE_TOLERANCE_M = 1e-6
"""A sample closer than this to the straight segment through its neighbours' run is merged."""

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
    """The buildings of one set as FCL convex pieces in an AABB-tree broad phase: built once,
    queried under a lock (an FCL manager is not made to be shared by threads)."""

    def __init__(self, buildings: Sequence[Building]) -> None:
        self._objects, self._owner = _collision_objects(
            [b.footprint for b in buildings],
            [b.min_height_m for b in buildings],
            [b.height_m for b in buildings],
            [b.id for b in buildings],
        )
        self._manager = _manager(self._objects)
        self._lock = threading.Lock()

    def __len__(self) -> int:
        """The number of convex pieces."""
        return len(self._objects)

    def contact(self, capsules: fcl.DynamicAABBTreeCollisionManager) -> str | None:
        """The id of a building one of `capsules` meets, or None."""
        if not self._objects:
            return None
        with self._lock:
            return _contact(self._manager, capsules, self._owner)


_SCENES: weakref.WeakKeyDictionary[PrismSet, FclScene] = weakref.WeakKeyDictionary()
_SCENES_LOCK = threading.Lock()


def fcl_scene_for(prisms: PrismSet) -> FclScene:
    """The FCL scene of `prisms`' buildings, built on first use and kept as long as `prisms`
    (an `ObstacleIndex` keeps its `PrismSet` for its life, so a city's scene is built once)."""
    with _SCENES_LOCK:
        scene = _SCENES.get(prisms)
        if scene is None:
            scene = FclScene(prisms.buildings)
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
        objects, owner = _collision_objects(
            [v.footprint for v in volumes],
            [v.floor_m for v in volumes],
            [v.ceiling_m for v in volumes],
            [v.id for v in volumes],
        )
        hit = _contact(_manager(objects), capsules, owner)
        if hit is not None:
            return FclReport(hit, is_volume=True)
    return FclReport(None)


def fcl_violations(
    samples: FloatArray,
    prisms: PrismSet,
    radius_m: float,
    volumes: Sequence[KeepOutVolume] = (),
) -> list[str]:
    """`fcl_check` in the words of `core.verify.violations`: empty when the path is clear."""
    report = fcl_check(samples, prisms, radius_m, volumes)
    if report.clear:
        return []
    kind = "keep-out volume" if report.is_volume else "building"
    return [
        f"the FCL check finds the path within the safety distance {radius_m} m of "
        f"{kind} {report.obstacle_id!r}"
    ]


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
        if length == 0.0:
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
    moved = np.concatenate(([True], np.any(points[1:] != points[:-1], axis=1)))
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
    without contact points; only a collision is run again with them, to name the obstacle."""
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
    return "?"


def _convex_pieces(footprint: Polygon | MultiPolygon) -> list[FloatArray]:
    """The footprint as convex polygons whose union it is, each as a (k, 2) counter-clockwise
    vertex array without the closing vertex: a convex polygon without holes as itself, any
    other as its constrained Delaunay triangles merged into convex pieces."""
    polygons = list(footprint.geoms) if isinstance(footprint, MultiPolygon) else [footprint]
    pieces: list[FloatArray] = []
    for polygon in polygons:
        hull_area = float(polygon.convex_hull.area)
        convex = not polygon.interiors and hull_area - float(polygon.area) <= (
            _CONVEX_AREA_SLACK * max(hull_area, 1.0)
        )
        if convex:
            ring = shapely.geometry.polygon.orient(polygon, 1.0).exterior
            pieces.append(np.asarray(ring.coords, dtype=float)[:-1, :2])
        else:
            pieces.extend(np.asarray(piece, dtype=float) for piece in _merged_triangles(polygon))
    return pieces


Vertex = tuple[float, float]


def _merged_triangles(polygon: Polygon) -> list[list[Vertex]]:
    """Hertel-Mehlhorn: the constrained Delaunay triangulation of `polygon` (holes honoured,
    no new vertices), then every diagonal removed whose two pieces make a convex one. The
    pieces tile the polygon exactly, and are at most four times as many as the fewest
    convex pieces that do."""
    triangulation = shapely.constrained_delaunay_triangles(polygon)
    pieces: dict[int, list[Vertex]] = {}
    for key, triangle in enumerate(shapely.get_parts(triangulation)):
        if triangle.area > 0.0:
            ring = shapely.geometry.polygon.orient(triangle, 1.0).exterior.coords[:-1]
            pieces[key] = [(float(x), float(y)) for x, y in ring]
    owner: dict[tuple[Vertex, Vertex], int] = {}
    for key, ring in pieces.items():
        for u, v in zip(ring, ring[1:] + ring[:1], strict=True):
            owner[(u, v)] = key
    for (u, v), first in list(owner.items()):
        second = owner.get((v, u))
        if second is None or owner.get((u, v)) != first or first == second:
            continue
        merged = _joined(pieces[first], pieces[second], u, v)
        if merged is None:
            continue
        del pieces[second]
        pieces[first] = merged
        for a, b in zip(merged, merged[1:] + merged[:1], strict=True):
            owner[(a, b)] = first
        owner.pop((u, v), None)
        owner.pop((v, u), None)
    return list(pieces.values())


def _joined(first: list[Vertex], second: list[Vertex], u: Vertex, v: Vertex) -> list[Vertex] | None:
    """The union of two counter-clockwise convex pieces sharing the edge u-v (u to v in
    `first`), when it is convex; else None."""
    i, j = first.index(v), second.index(u)
    # first from v round to u, then second from u round to v, ends not repeated.
    ring = first[i:] + first[:i]
    other = second[j:] + second[:j]
    merged = ring + other[1:-1]
    n = len(merged)
    for corner in (0, len(ring) - 1):
        a, b, c = merged[corner - 1], merged[corner], merged[(corner + 1) % n]
        cross = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0])
        if cross < 0.0:
            return None
    return merged


def _prism_geometry(
    outline: FloatArray, floor_m: float, top_m: float
) -> tuple[fcl.Convex, fcl.Transform]:
    """A solid convex prism over a convex counter-clockwise outline, from `floor_m` to `top_m`:
    its vertices about its own centre (GJK is better conditioned near the origin) and the
    transform placing it."""
    centre = np.array([*outline.mean(axis=0), 0.5 * (floor_m + top_m)])
    n = len(outline)
    local = outline - centre[:2]
    half = 0.5 * (top_m - floor_m)
    vertices = np.vstack(
        (np.column_stack((local, np.full(n, -half))), np.column_stack((local, np.full(n, half))))
    )
    faces: list[int] = [n, *range(n - 1, -1, -1), n, *range(n, 2 * n)]
    for i in range(n):
        j = (i + 1) % n
        faces += [4, i, j, n + j, n + i]
    return fcl.Convex(vertices, n + 2, faces), fcl.Transform(centre)


def _collision_objects(
    footprints: Sequence[Polygon | MultiPolygon],
    floors_m: Sequence[float],
    tops_m: Sequence[float],
    ids: Sequence[str],
) -> tuple[list[fcl.CollisionObject], dict[int, str]]:
    """Collision objects for prisms, and the obstacle id of each object's geometry, keyed by
    the geometry's `id()` (FCL's contacts name geometries; the objects keep them alive)."""
    objects: list[fcl.CollisionObject] = []
    owner: dict[int, str] = {}
    for footprint, floor, top, obstacle_id in zip(footprints, floors_m, tops_m, ids, strict=True):
        low = floor if floor > 0 else GROUND_FLOOR_M
        high = min(top, CEILING_CAP_M)
        for outline in _convex_pieces(footprint):
            geometry, transform = _prism_geometry(outline, low, high)
            objects.append(fcl.CollisionObject(geometry, transform))
            owner[id(geometry)] = obstacle_id
    return objects, owner
