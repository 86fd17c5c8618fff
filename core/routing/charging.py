"""Optimal charging-station insertion for a fixed customer order (eq. 1), by label setting.

Given the order in which a route visits its customers, choose where to detour to a charging node
(a station or the depot), and which one, so that the energy since the last charge never exceeds
the limit and the added cost is least. A detour between two consecutive customers may chain
several charging nodes (needed when a customer lies beyond one battery's reach of the nearest
station); chains are shortest paths in the graph of charging nodes whose hops a full battery can
fly even fully loaded, so they are safe for any load.

Labels at a customer are (energy since the last charge on arrival, cost so far); a label with
both more energy used and more cost is dominated and dropped. A detour resets the energy to the
last hop's, so at most one label per charging node survives a gap: the label sets stay small
and the result is exact for the given order (up to the chain restriction above).
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np

from core.routing.problem import RoutingProblem

_INF = float("inf")


@dataclass(frozen=True)
class ChargeGraph:
    """Shortest chains between charging nodes: `cost[a, b]` over hops a full battery can fly
    with the vehicle full; `next_hop[a, b]` rebuilds them. Indices are positions in
    `problem.charge_nodes`."""

    cost: np.ndarray
    next_hop: np.ndarray


_GRAPHS: weakref.WeakKeyDictionary[RoutingProblem, ChargeGraph] = weakref.WeakKeyDictionary()
"""One graph per live problem, freed with it (problems can be large)."""


def charge_graph(problem: RoutingProblem) -> ChargeGraph:
    """Floyd-Warshall over the charging nodes (the depot and the stations), once per problem."""
    if problem not in _GRAPHS:
        _GRAPHS[problem] = _floyd_warshall(problem)
    return _GRAPHS[problem]


def _floyd_warshall(problem: RoutingProblem) -> ChargeGraph:
    q = problem.charge_nodes
    cost = problem.cost[np.ix_(q, q)].copy()
    energy = (
        problem.energy_fixed_wh[np.ix_(q, q)]
        + problem.energy_per_kg_wh[np.ix_(q, q)] * problem.capacity
    )
    cost[energy > problem.energy_limit_wh] = _INF
    np.fill_diagonal(cost, 0.0)
    size = len(q)
    next_hop = np.tile(np.arange(size), (size, 1))
    for k in range(size):
        via = cost[:, k : k + 1] + cost[k : k + 1, :]
        better = via < cost
        cost = np.where(better, via, cost)
        next_hop = np.where(better, next_hop[:, k : k + 1], next_hop)
    return ChargeGraph(cost=cost, next_hop=next_hop)


def chain(graph: ChargeGraph, problem: RoutingProblem, a: int, b: int) -> list[int]:
    """Charging nodes (problem node ids) on the chain from position `a` to position `b`."""
    nodes = [int(problem.charge_nodes[a])]
    while a != b:
        a = int(graph.next_hop[a, b])
        nodes.append(int(problem.charge_nodes[a]))
    return nodes


def route_loads(problem: RoutingProblem, order: list[int] | tuple[int, ...]) -> np.ndarray:
    """Load on board when leaving the depot and each customer of `order` in turn."""
    demands = problem.demand[list(order)] if order else np.zeros(0)
    total = float(np.sum(demands))
    return total - np.concatenate(([0.0], np.cumsum(demands)))


@dataclass(frozen=True)
class Insertion:
    """The best route through `order` with charging detours, and its cost."""

    route: tuple[int, ...]
    cost: float


def insert_stations(
    problem: RoutingProblem, order: list[int] | tuple[int, ...], start: int = 0, end: int = 0
) -> Insertion | None:
    """Cheapest battery-feasible route visiting the customers in `order` (without the depot at
    either end), or None when no choice of charging detours makes it feasible. The returned
    route lists customers and charging nodes between leaving and re-entering the depot; a 0
    inside it is a pass through the depot to recharge. A fleet's drone can leave from and land
    at other charging nodes (`start`, `end`: its depots, which the fleet layer lists among the
    stations so that they recharge too)."""
    limit = problem.energy_limit_wh
    nodes = [start, *order, end]
    loads = route_loads(problem, order)
    q = problem.charge_nodes
    graph = charge_graph(problem)
    energy = problem.energy_fixed_wh
    per_kg = problem.energy_per_kg_wh
    cost = problem.cost

    # One array per gap: energies, costs, and the parent label of each label.
    label_r = np.zeros(1)
    label_c = np.zeros(1)
    history: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    for k in range(len(nodes) - 1):
        u, v, load = nodes[k], nodes[k + 1], loads[k]
        e_direct = energy[u, v] + per_kg[u, v] * load
        r_direct = label_r + e_direct
        c_direct = label_c + cost[u, v]
        a = energy[u, q] + per_kg[u, q] * load
        b = energy[q, v] + per_kg[q, v] * load
        feasible_in = label_r[:, None] + a[None, :] <= limit
        enter = np.where(feasible_in, label_c[:, None] + cost[u, q][None, :], _INF)
        through = enter[:, :, None] + graph.cost[None, :, :]
        flat = through.reshape(-1, len(q))
        best = np.argmin(flat, axis=0)
        c_via = flat[best, np.arange(len(q))] + cost[q, v]
        ok_via = np.isfinite(c_via) & (b <= limit)
        ok_direct = r_direct <= limit
        r_all = np.concatenate((r_direct[ok_direct], b[ok_via]))
        c_all = np.concatenate((c_direct[ok_direct], c_via[ok_via]))
        # Parent: (label index, entry position or -1, exit position or -1).
        via_best = best[ok_via]
        parents = np.concatenate(
            (
                np.stack(
                    (
                        np.flatnonzero(ok_direct),
                        np.full(ok_direct.sum(), -1),
                        np.full(ok_direct.sum(), -1),
                    ),
                    axis=1,
                ),
                np.stack((via_best // len(q), via_best % len(q), np.flatnonzero(ok_via)), axis=1),
            )
        )
        if len(r_all) == 0:
            return None
        order_r = np.lexsort((c_all, r_all))
        c_sorted = c_all[order_r]
        running = np.minimum.accumulate(c_sorted)
        keep = np.ones(len(c_sorted), dtype=bool)
        keep[1:] = c_sorted[1:] < running[:-1]
        kept = order_r[keep]
        label_r, label_c = r_all[kept], c_all[kept]
        history.append((label_r, label_c, parents[kept]))

    final = int(np.argmin(label_c))
    total = float(label_c[final])
    route: list[int] = []
    for k in range(len(history) - 1, -1, -1):
        parent, entry, exit_ = (int(x) for x in history[k][2][final])
        if k + 1 < len(nodes) - 1:
            route.append(nodes[k + 1])
        if entry >= 0:
            route.extend(reversed(chain(graph, problem, entry, exit_)))
        final = parent
    route.reverse()
    while route and route[0] == start:
        route.pop(0)
    while route and route[-1] == end:
        route.pop()
    return Insertion(route=tuple(route), cost=total)
