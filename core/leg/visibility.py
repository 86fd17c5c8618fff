"""A fallback for the waypoint search: shortest level path on a visibility graph.

The paper's tangent-guided search reasons about one obstacle at a time; in a dense city it can
box itself in (every fly-around point of a building falls inside a neighbour, or the goal
sits in a gap between two towers taller than the ceiling). When it fails, the leg is searched
again on a graph whose nodes are the corners of polygons circumscribing every nearby envelope
(grown by the search margin) at the cruise altitude, with lazy A*: edges are assumed free and
checked only when the search wants to use them, so only the edges near the shortest path cost
anything. What this graph cannot connect has, at that altitude, no way round at all. Whether a
node or an edge is clear is the airspace checker's rule (`core.airspace.checker`), the same one
the waypoint search keeps.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable, Sequence

import numpy as np

from core.airspace.checker import AirspaceChecker, pull_taut
from core.energy import energy_rates
from core.leg.search import TANGENT_CLEARANCE_M, Point3, SearchResult
from core.leg.waypoints import ellipse_polygon
from core.model import Decision, DecisionAction, Vehicle

Point2 = tuple[float, float]

POLYGON_SIDES = 8
CORRIDOR_MIN_M = 300.0
CORRIDOR_SHARE = 0.3
"""Envelopes within CORRIDOR_MIN_M (or this share of the leg's length, if more) of the
straight line take part."""
REPARENT_TRIES = 8
"""How many alternative predecessors a node whose edge proved blocked may try."""
PROBE_POPS = 150
"""Node expansions of the short search from each end that proves an enclosed end quickly."""
MAX_EDGE_M = 250.0
DENSE_NODES = 600
"""In a graph of more than DENSE_NODES nodes, the longest edge the search relaxes (the result
is pulled taut with longer ones)."""
FALLBACK_SHARE = 0.4
"""Share of the remaining budget each altitude of `level_detour` may use."""


def level_detour(
    checker: AirspaceChecker,
    start: Point3,
    goal: Sequence[float],
    vehicle: Vehicle,
    payload_kg: float,
    deadline: float,
) -> SearchResult | None:
    """The shortest level way round on the visibility graph of the envelopes, for when the
    tangent-guided search boxes itself in, for a vehicle that can gain height over its start:
    at the start's altitude, and also just under the ceiling, where few buildings still stand
    in the way. The cheaper of the two in energy (the climb included) wins."""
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
        "visibility graph of the envelopes (the tangent search was boxed in)",
    )
    return SearchResult(points, (decision,))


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
    is none or time runs out."""
    xy = np.asarray(_nodes(checker, start, goal, altitude_m, clearance_m), dtype=float)
    blocked: set[tuple[int, int]] = set()

    def free(a: int, b: int) -> bool:
        if (a, b) in blocked or (b, a) in blocked:
            return False
        p0 = (xy[a, 0], xy[a, 1], altitude_m)
        p1 = (xy[b, 0], xy[b, 1], altitude_m)
        if checker.segment_clear(p0, p1):
            return True
        blocked.add((a, b))
        return False

    # A start or goal walled in at this altitude would make a full search explore everything
    # reachable from the other end before giving up: a short search from each end first
    # either finds the way, or proves that end enclosed.
    path: list[int] | None = None
    for source, target, pops in ((0, 1, PROBE_POPS), (1, 0, PROBE_POPS), (0, 1, None)):
        found, exhausted = _lazy_astar(xy, source, target, free, deadline, pops)
        if found is not None:
            path = found if source == 0 else found[::-1]
            break
        if exhausted or time.monotonic() > deadline:
            return None
    if path is None:
        return None
    taut = pull_taut(len(path), lambda i, j: free(path[i], path[j]))
    return [(float(xy[path[k], 0]), float(xy[path[k], 1])) for k in taut]


def _lazy_astar(
    xy: np.ndarray,
    source: int,
    target: int,
    free: Callable[[int, int], bool],
    deadline: float,
    max_pops: int | None,
) -> tuple[list[int] | None, bool]:
    """Lazy A* from node `source` to `target` (edges checked only when used). Returns the node
    path, or None and whether the search was exhausted (no path at all) rather than stopped
    by `max_pops` or the deadline."""
    n = len(xy)
    g = np.full(n, np.inf)
    parent = np.full(n, -1, dtype=np.int64)
    verified = np.zeros(n, dtype=bool)
    closed = np.zeros(n, dtype=bool)
    heuristic = np.hypot(xy[:, 0] - xy[target, 0], xy[:, 1] - xy[target, 1])
    g[source] = 0.0
    verified[source] = True
    pops = 0
    while True:
        if time.monotonic() > deadline or (max_pops is not None and pops >= max_pops):
            return None, False
        pops += 1
        f = np.where(closed, np.inf, g + heuristic)
        v = int(np.argmin(f))
        if not math.isfinite(f[v]):
            return None, True
        if not verified[v]:
            if free(int(parent[v]), v):
                verified[v] = True
            else:
                _reparent(v, xy, g, parent, verified, closed, free)
                continue
        closed[v] = True
        if v == target:
            break
        step = np.hypot(xy[:, 0] - xy[v, 0], xy[:, 1] - xy[v, 1])
        # In a dense graph short edges only (and the one to the target): long ones are nearly
        # always blocked there, and each costs a check against every envelope along it; the
        # path is pulled taut afterwards. A sparse graph keeps every edge, or it could fall
        # apart.
        reach = step <= MAX_EDGE_M if n > DENSE_NODES else np.ones(n, dtype=bool)
        reach[target] = True
        better = (~closed) & reach & (g[v] + step < g - 1e-9)
        g[better] = g[v] + step[better]
        parent[better] = v
        verified[better] = False
    path = [target]
    while path[-1] != source:
        path.append(int(parent[path[-1]]))
    path.reverse()
    return path, False


def _reparent(
    v: int,
    xy: np.ndarray,
    g: np.ndarray,
    parent: np.ndarray,
    verified: np.ndarray,
    closed: np.ndarray,
    free: Callable[[int, int], bool],
) -> None:
    """Give node v the best closed predecessor whose edge is free, or drop it for now."""
    candidates = np.flatnonzero(closed)
    cost = g[candidates] + np.hypot(xy[candidates, 0] - xy[v, 0], xy[candidates, 1] - xy[v, 1])
    for k in np.argsort(cost)[:REPARENT_TRIES]:
        u = int(candidates[k])
        if free(u, v):
            g[v] = cost[k]
            parent[v] = u
            verified[v] = True
            return
    g[v] = np.inf
    parent[v] = -1


def _nodes(
    checker: AirspaceChecker,
    start: Point2,
    goal: Point2,
    altitude_m: float,
    clearance_m: float,
) -> list[Point2]:
    """Start, goal, then the clear corners of polygons round the envelopes near the leg and
    round every keep-out."""
    reach = max(CORRIDOR_MIN_M, CORRIDOR_SHARE * math.dist(start, goal))
    corners = [
        corner
        for ellipse in checker.ellipses_near(start, goal, reach, altitude_m, clearance_m)
        for corner in ellipse_polygon(ellipse, POLYGON_SIDES)
    ]
    corners += checker.keep_out_corners(altitude_m, clearance_m)
    return [start, goal] + [c for c in corners if checker.point_clear((*c, altitude_m))]
