"""SAS: sparse A* (Szczerba et al. 2000, the paper's ref. 27) on a 3D lattice.

Szczerba's sparse A* searches a lattice whose successors are pruned by the vehicle's
constraints while they are generated (minimum leg length, maximum turn per leg, climb limit),
so the open list stays small. Here: legs of 20 m horizontally (28 m on diagonals) in one of 8
headings, turning at most 45 degrees per leg, and changing altitude by 0 or +-10 m per leg
within the cruise band (10 m over 20 m is 27 degrees, inside the 30-degree pitch limit). The
cost is the energy of the leg (eq. 2, corrected) and the heuristic the level-flight energy of
the straight horizontal distance to the goal, which is admissible. A leg is kept only if its
segment clears the envelopes grown by the search margin.

The lattice path is then smoothed (string pulling) and made flyable with our 3D Dubins paths,
see `bench.baselines.common.finish`.
"""

from __future__ import annotations

import heapq
import math
import time
from collections.abc import Sequence

from bench.baselines.common import Point3, air_ends, finish, search_checker
from core.airspace.checker import hard_margin_m
from core.airspace.obstacles import ObstacleIndex
from core.energy import energy_rates
from core.model import FloatArray, PlanningParams, Vehicle

STEP_M = 20.0
LEVEL_STEP_M = 10.0
HEADINGS = 8
MARGIN_FACTOR = 0.8
"""Search margin in horizontal turning radii: room for the Dubins rounding afterwards."""


def sas(
    start: Sequence[float],
    goal: Sequence[float],
    index: ObstacleIndex,
    vehicle: Vehicle,
    params: PlanningParams,
    budget_s: float,
) -> FloatArray | None:
    """Sparse A* over the lattice, smoothed; None when no path is found within the budget."""
    deadline = time.perf_counter() + budget_s
    layer = index.layer(params.safety_distance_m)
    hard = hard_margin_m(params.sample_step_m)
    grow = hard + MARGIN_FACTOR * vehicle.min_turn_radius_m
    checker = search_checker(layer, params, grow)
    cruise, ceiling = params.cruise_altitude_m, params.max_altitude_m
    a, b = air_ends(start, goal, cruise, vehicle, checker)
    rates = energy_rates(vehicle, 0.0)
    levels = max(0, math.floor((ceiling - cruise) / LEVEL_STEP_M + 1e-9))
    moves = [
        (math.cos(k * 2 * math.pi / HEADINGS), math.sin(k * 2 * math.pi / HEADINGS))
        for k in range(HEADINGS)
    ]
    # On diagonals, move one cell in each axis so the lattice stays a lattice.
    offsets = [(round(dx), round(dy)) for dx, dy in moves]

    def position(i: int, j: int, k: int) -> Point3:
        return (a[0] + i * STEP_M, a[1] + j * STEP_M, cruise + k * LEVEL_STEP_M)

    def h(p: Point3) -> float:
        return rates.per_metre_wh * math.hypot(b[0] - p[0], b[1] - p[1])

    first_heading = round(math.atan2(b[1] - a[1], b[0] - a[0]) / (2 * math.pi / HEADINGS))
    first_heading %= HEADINGS
    start_key = (0, 0, 0, first_heading)
    g_cost = {start_key: 0.0}
    parent: dict[tuple[int, int, int, int], tuple[int, int, int, int] | None] = {start_key: None}
    open_heap = [(h(a), 0.0, start_key)]
    reach = STEP_M * 1.5
    goal_key: tuple[int, int, int, int] | None = None
    expansions = 0
    while open_heap:
        expansions += 1
        if expansions % 256 == 0 and time.perf_counter() > deadline:
            return None
        _, g, key = heapq.heappop(open_heap)
        if g > g_cost.get(key, math.inf) + 1e-12:
            continue
        i, j, k, heading = key
        p = position(i, j, k)
        if math.hypot(b[0] - p[0], b[1] - p[1]) <= reach and checker.segment_clear(p, b):
            goal_key = key
            break
        for turn in (-1, 0, 1):
            nh = (heading + turn) % HEADINGS
            di, dj = offsets[nh]
            for dk in (0, 1, -1):
                nk = k + dk
                if nk < 0 or nk > levels:
                    continue
                q = position(i + di, j + dj, nk)
                nkey = (i + di, j + dj, nk, nh)
                cost = g + rates.segment_wh(math.hypot(q[0] - p[0], q[1] - p[1]), q[2] - p[2])
                if cost >= g_cost.get(nkey, math.inf):
                    continue
                if not checker.point_clear(q) or not checker.segment_clear(p, q):
                    continue
                g_cost[nkey] = cost
                parent[nkey] = key
                heapq.heappush(open_heap, (cost + h(q), cost, nkey))
    if goal_key is None:
        return None
    chain: list[Point3] = [b]
    node: tuple[int, int, int, int] | None = goal_key
    while node is not None:
        chain.append(position(*node[:3]))
        node = parent[node]
    chain.reverse()
    return finish(
        start, goal, chain, layer, vehicle, params, (hard + 0.3 * vehicle.min_turn_radius_m, grow)
    )
