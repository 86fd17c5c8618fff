"""A fallback for the waypoint search: shortest level path on a visibility graph.

The paper's tangent-guided search reasons about one obstacle at a time; in a dense city it can
box itself in (every fly-around point of a building falls inside a neighbour, or the goal
sits in a gap between two towers taller than the ceiling). When it fails, the leg is searched
again on a graph whose nodes are the corners of polygons circumscribing every nearby envelope
(grown by the search margin) at the cruise altitude, with Dijkstra in compiled code (scipy).
A small graph is complete and searched lazily (edges checked only where a shortest path uses
them); a dense one uses the city's edges at that altitude, checked once in batches and shared
by every leg (`core.leg.level_graph`). What this graph cannot connect has, at that altitude,
no way round at all. Whether a node or an edge is clear is the airspace checker's rule
(`core.airspace.checker`), the same one the waypoint search keeps.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import cKDTree

from core.airspace.checker import AirspaceChecker, pull_taut
from core.energy import energy_rates
from core.leg.level_graph import MAX_EDGE_M, LevelGraph, level_graph
from core.leg.search import TANGENT_CLEARANCE_M, Point3, SearchResult
from core.model import Decision, DecisionAction, FloatArray, Vehicle

Point2 = tuple[float, float]

CORRIDOR_MIN_M = 300.0
CORRIDOR_SHARE = 0.3
"""Envelopes within CORRIDOR_MIN_M (or this share of the leg's length, if more) of the
straight line take part."""
DENSE_NODES = 200
"""A graph of more nodes keeps only the edges up to MAX_EDGE_M (the city's checked ones) and
this leg's own; up to this many, it is complete."""
FALLBACK_SHARE = 0.4
"""Share of the remaining budget each altitude of `level_detour` may use."""


@dataclass(frozen=True)
class Detour:
    """A level way round, and its energy from the start (the climb to its altitude and the
    descent to the goal included), in the terms of the waypoint search's costs."""

    result: SearchResult
    energy_wh: float


def level_detour(
    checker: AirspaceChecker,
    start: Point3,
    goal: Sequence[float],
    vehicle: Vehicle,
    payload_kg: float,
    deadline: float,
) -> Detour | None:
    """The shortest level way round on the visibility graph of the envelopes, for when the
    tangent-guided search boxes itself in or takes long (then it is the search's incumbent),
    for a vehicle that can gain height over its start: at the start's altitude, and also just
    under the ceiling, where few buildings still stand in the way. The cheaper of the two in
    energy (the climb included) wins."""
    rates = energy_rates(vehicle, payload_kg)
    altitudes = [start[2]]
    high = checker.ceiling_m - 1.0
    if high > start[2] + 1.0:
        altitudes.insert(0, high)
    best: tuple[float, tuple[Point3, ...], float] | None = None
    for altitude in altitudes:
        # Each altitude gets a share of what is left: a level that is walled in can take
        # long to prove so, and must not starve the other.
        now = time.monotonic()
        if now >= deadline:
            break  # building this level's graph would only overrun the budget
        share = min(deadline, now + FALLBACK_SHARE * (deadline - now))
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
        DecisionAction.FLY_AROUND,
        None,
        f"shortest way round at {altitude:.1f} m on the "
        "visibility graph of the envelopes (the tangent search boxed itself in, or could "
        "not beat it)",
    )
    return Detour(SearchResult(points, (decision,)), best[0])


def shortest_level_path(
    checker: AirspaceChecker,
    start: Point2,
    goal: Point2,
    altitude_m: float,
    clearance_m: float,
    deadline: float,
) -> list[Point2] | None:
    """The shortest polyline from `start` to `goal` at `altitude_m` whose segments the checker
    finds clear, through corners `clearance_m` outside the grown envelopes, or None when there
    is none or time runs out.

    A graph of up to DENSE_NODES nodes is complete, searched lazily: Dijkstra (compiled, in
    scipy) assumes every unchecked edge free, the edges of the path it finds are checked, the
    blocked ones dropped, until a path of checked edges remains, which is then the shortest of
    the complete graph. A denser graph keeps edges up to MAX_EDGE_M, checked once for every
    leg of the city at that altitude and margin (`LevelGraph`, cached), plus this leg's edges
    from its ends; the path is then checked with the leg's own checker too."""
    if altitude_m > checker.ceiling_m:
        return None
    nodes = _corridor(checker, start, goal, altitude_m, clearance_m)
    if len(nodes.xy) <= DENSE_NODES:
        path = _lazy_complete(checker, nodes.xy, altitude_m, deadline)
    else:
        path = _sparse(checker, nodes, altitude_m, deadline)
    if path is None:
        return None
    # String pulling asks about many pairs of the path's nodes: all of them in one batch.
    xy = nodes.xy
    i, j = np.triu_indices(len(path), k=2)
    chain = np.asarray(path)
    jumps = np.zeros((len(path), len(path)), dtype=bool)
    jumps[i, j] = checker.segments_clear(_ends(xy, chain[i], chain[j], altitude_m))
    taut = pull_taut(len(path), lambda a, b: bool(jumps[a, b]))
    return [(float(xy[path[k], 0]), float(xy[path[k], 1])) for k in taut]


@dataclass(frozen=True)
class _Nodes:
    """The nodes of one leg's graph: start (0), goal (1), then corners; `shared[k]` is the
    node's index in the city's `LevelGraph` (-1 for this leg's own: its ends, keep-out
    corners)."""

    xy: FloatArray
    shared: np.ndarray
    graph: LevelGraph


def _ends(
    xy: FloatArray, i: Sequence[int] | np.ndarray, j: Sequence[int] | np.ndarray, z: float
) -> FloatArray:
    """Rows x0, y0, z0, x1, y1, z1 of the level segments from nodes i to nodes j."""
    a, b = xy[np.asarray(i, dtype=np.int64)], xy[np.asarray(j, dtype=np.int64)]
    zs = np.full((len(a), 1), z)
    return np.hstack([a, zs, b, zs])


def _route(count: int, rows: np.ndarray, cols: np.ndarray, weights: FloatArray) -> list[int] | None:
    """The shortest node path from 0 to 1 on the undirected graph of these edges (Dijkstra in
    scipy), or None."""
    matrix = csr_matrix((np.maximum(weights, 1e-12), (rows, cols)), shape=(count, count))
    _, parent = dijkstra(matrix, directed=False, indices=0, return_predecessors=True)
    if parent[1] < 0:
        return None
    path = [1]
    while path[-1] != 0:
        path.append(int(parent[path[-1]]))
    return path[::-1]


def _lazy_complete(
    checker: AirspaceChecker, xy: FloatArray, altitude_m: float, deadline: float
) -> list[int] | None:
    """The shortest path of the complete graph, edges checked only when a shortest path uses
    them (every path found is a lower bound, so the first one of checked edges is optimal).
    Where a path's edge is blocked, every edge of both its ends is checked at once (in one
    batch): a node that meets one blocked edge usually meets many."""
    count = len(xy)
    rows, cols = np.triu_indices(count, k=1)
    weights = np.hypot(xy[rows, 0] - xy[cols, 0], xy[rows, 1] - xy[cols, 1])
    known = np.zeros(len(rows), dtype=bool)
    alive = np.ones(len(rows), dtype=bool)
    expanded = np.zeros(count, dtype=bool)

    def check(edges: np.ndarray) -> None:
        edges = edges[~known[edges]]
        known[edges] = True
        clear = checker.segments_clear(_ends(xy, rows[edges], cols[edges], altitude_m))
        alive[edges[~clear]] = False

    while time.monotonic() <= deadline:
        path = _route(count, rows[alive], cols[alive], weights[alive])
        if path is None:
            return None
        used = _upper(count, np.asarray(path[:-1]), np.asarray(path[1:]))
        if known[used].all():
            return path
        check(used)
        blocked = used[~alive[used]]
        ends = np.unique(np.concatenate([rows[blocked], cols[blocked]]))
        ends = ends[~expanded[ends]]
        if len(ends):
            expanded[ends] = True
            check(np.flatnonzero(np.isin(rows, ends) | np.isin(cols, ends)))
    return None


def _upper(count: int, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Positions of the edges (i, j) in the upper triangle (row-major, as np.triu_indices)."""
    a, b = np.minimum(i, j), np.maximum(i, j)
    position: np.ndarray = a * count - a * (a + 1) // 2 + (b - a - 1)
    return position


def _sparse(
    checker: AirspaceChecker, nodes: _Nodes, altitude_m: float, deadline: float
) -> list[int] | None:
    """The shortest path on the city's checked edges among the corridor's corners and this
    leg's own edges from its ends (and keep-out corners); an edge the leg's checker refuses
    (a keep-out) is dropped and the search repeated."""
    xy, shared = nodes.xy, nodes.shared
    own = np.flatnonzero(shared < 0)
    corners = np.flatnonzero(shared >= 0)
    rows, cols = nodes.graph.edges_among(checker.layer, shared[corners])
    rows, cols = corners[rows], corners[cols]
    # This leg's own nodes: to every node within MAX_EDGE_M, and to each other.
    tree = cKDTree(xy)
    near = tree.query_ball_point(xy[own], MAX_EDGE_M)
    i = np.concatenate(
        [np.full(len(n), o) for o, n in zip(own.tolist(), near, strict=True)] + [own]
    )
    j = np.concatenate([np.asarray(n, dtype=np.int64) for n in near] + [own])
    # Each unordered pair once, in order (a leg among many keep-out corners has thousands).
    first, second = np.triu_indices(len(own), k=1)
    i, j = np.concatenate([i, own[first]]), np.concatenate([j, own[second]])
    lo, hi = np.minimum(i, j), np.maximum(i, j)
    apart = lo != hi
    extra = np.unique(np.column_stack([lo[apart], hi[apart]]).astype(np.int64), axis=0)
    clear = checker.segments_clear(_ends(xy, extra[:, 0], extra[:, 1], altitude_m))
    rows = np.concatenate([rows, extra[clear, 0]])
    cols = np.concatenate([cols, extra[clear, 1]])
    alive = np.ones(len(rows), dtype=bool)
    weights = np.hypot(xy[rows, 0] - xy[cols, 0], xy[rows, 1] - xy[cols, 1])
    while time.monotonic() <= deadline:
        path = _route(len(xy), rows[alive], cols[alive], weights[alive])
        if path is None:
            return None
        a, b = np.array(path[:-1]), np.array(path[1:])
        refused = ~checker.segments_clear(_ends(xy, a, b, altitude_m))
        if not refused.any():
            return path
        for u, v in zip(a[refused].tolist(), b[refused].tolist(), strict=True):
            alive &= ~(((rows == u) & (cols == v)) | ((rows == v) & (cols == u)))
    return None


def _corridor(
    checker: AirspaceChecker,
    start: Point2,
    goal: Point2,
    altitude_m: float,
    clearance_m: float,
) -> _Nodes:
    """Start, goal, then the clear corners of polygons round the envelopes near the leg and
    round every keep-out."""
    graph = level_graph(checker.layer, checker.margins, altitude_m, clearance_m)
    reach = max(CORRIDOR_MIN_M, CORRIDOR_SHARE * math.dist(start, goal))
    near = checker.envelopes_near(start, goal, reach, altitude_m)
    chosen = np.flatnonzero(np.isin(graph.envelope, near))
    if checker.keep_out:
        chosen = chosen[checker.points_clear(_with_z(graph.xy[chosen], altitude_m))]
    fenced = np.asarray(checker.keep_out_corners(altitude_m, clearance_m), dtype=float)
    fenced = fenced.reshape(-1, 2)
    fenced = fenced[checker.points_clear(_with_z(fenced, altitude_m))]
    xy = np.vstack([np.asarray([start, goal], dtype=float), graph.xy[chosen], fenced])
    shared = np.concatenate([[-1, -1], chosen, np.full(len(fenced), -1)]).astype(np.int64)
    return _Nodes(xy, shared, graph)


def _with_z(xy: FloatArray, z: float) -> FloatArray:
    return np.column_stack([xy, np.full(len(xy), z)])
