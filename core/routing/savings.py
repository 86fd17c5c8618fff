"""The seed paper's sequencing (Section 4.2.1): Clarke-Wright savings, then greedy stations.

Routes are merged by savings on the arc cost (the energy estimate for drones) under the payload
capacity only, as in the paper; charging nodes are then inserted greedily along each route: fly
on while the next stop leaves enough energy to reach some charging node afterwards, otherwise
detour first through the cheapest charging node reachable now. A route the greedy pass cannot
make feasible is cut where it fails, so the method always returns a feasible answer.
"""

from __future__ import annotations

import numpy as np

from core.routing.charging import insert_stations, route_loads
from core.routing.problem import RoutingProblem
from core.routing.solution import Route


def savings_orders(problem: RoutingProblem, customers: list[int]) -> list[list[int]]:
    """Parallel Clarke-Wright: customer orders of the merged routes."""
    cost = problem.cost
    routes: dict[int, list[int]] = {c: [c] for c in customers}
    route_of = {c: c for c in customers}
    load = {c: float(problem.demand[c]) for c in customers}
    idx = np.array(customers, dtype=np.intp)
    if len(idx) < 2:
        return [list(r) for r in routes.values()]
    saving = cost[0, idx][:, None] + cost[idx, 0][None, :] - cost[np.ix_(idx, idx)]
    rows, cols = np.triu_indices(len(idx), k=1)
    ranked = np.argsort(-saving[rows, cols], kind="stable")
    for k in ranked:
        if saving[rows[k], cols[k]] <= 0:
            break
        i, j = int(idx[rows[k]]), int(idx[cols[k]])
        ri, rj = route_of[i], route_of[j]
        if ri == rj or load[ri] + load[rj] > problem.capacity:
            continue
        a, b = routes[ri], routes[rj]
        if a[-1] == i and b[0] == j:
            merged = a + b
        elif a[0] == i and b[-1] == j:
            merged = b + a
        elif a[-1] == i and b[-1] == j:
            merged = a + b[::-1]
        elif a[0] == i and b[0] == j:
            merged = a[::-1] + b
        else:
            continue
        routes[ri] = merged
        load[ri] += load.pop(rj)
        del routes[rj]
        for c in b:
            route_of[c] = ri
    return list(routes.values())


def greedy_stations(problem: RoutingProblem, order: list[int]) -> Route | None:
    """Insert charging nodes greedily along `order`; None when the greedy pass gets stuck."""
    limit = problem.energy_limit_wh
    q = problem.charge_nodes
    loads = route_loads(problem, order)
    route: list[int] = []
    used, prev = 0.0, 0
    for k, node in enumerate([*order, 0]):
        load = float(loads[k])
        after = load - float(problem.demand[node])

        def fits(
            start: int,
            start_used: float,
            node: int = node,
            load: float = load,
            after: float = after,
        ) -> bool:
            arrive = start_used + problem.arc_energy_wh(start, node, load)
            if node == 0:
                return arrive <= limit
            escape = problem.energy_fixed_wh[node, q] + problem.energy_per_kg_wh[node, q] * after
            return arrive + float(np.min(escape)) <= limit

        if not fits(prev, used):
            reach = used + (
                problem.energy_fixed_wh[prev, q] + problem.energy_per_kg_wh[prev, q] * load
            )
            detour = problem.cost[prev, q] + problem.cost[q, node]
            options = [
                (float(detour[i]), int(q[i]))
                for i in range(len(q))
                if reach[i] <= limit and int(q[i]) != prev and fits(int(q[i]), 0.0)
            ]
            if not options:
                return None
            station = min(options)[1]
            route.append(station)
            used, prev = 0.0, station
        used += problem.arc_energy_wh(prev, node, load)
        if node != 0:
            route.append(node)
        prev = node
    return tuple(route)


def savings_routes(problem: RoutingProblem, customers: list[int]) -> list[Route]:
    """The paper's method over the servable `customers`."""
    routes: list[Route] = []
    for order in savings_orders(problem, customers):
        routes.extend(_greedy_or_split(problem, order))
    return routes


def _greedy_or_split(problem: RoutingProblem, order: list[int]) -> list[Route]:
    """Greedy stations on `order`; where that fails, cut the order into the longest prefixes the
    greedy pass (or, for a lone customer, the exact insertion) can handle."""
    whole = greedy_stations(problem, order)
    if whole is not None:
        return [whole]
    pieces: list[Route] = []
    start = 0
    while start < len(order):
        end, best = start + 1, None
        while end <= len(order):
            attempt = greedy_stations(problem, order[start:end])
            if attempt is None:
                break
            best, end = attempt, end + 1
        if best is None:
            single = insert_stations(problem, order[start : start + 1])
            if single is None:
                raise ValueError(f"customer {order[start]} is not servable")
            best, end = single.route, start + 2
        pieces.append(best)
        start = end - 1
    return pieces
