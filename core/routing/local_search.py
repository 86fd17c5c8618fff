"""Local search on the true objective: route cost including the optimal charging detours.

Moves act on customer orders only (relocate, exchange, or-opt of 2-3 customers, 2-opt within a
route and 2-opt* between routes, over each customer's nearest neighbours); every changed route
is re-priced by exact station insertion (charging.py), so stations move with the customers.
That pricing is costly, so a move is priced only when its station-free cost could beat the
current cost: a route's cost with stations is never below its cost without them. Iterated with
small random kicks while the time budget lasts; the best solution seen is kept.
"""

from __future__ import annotations

import random
import time
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from core.routing.charging import insert_stations
from core.routing.problem import RoutingProblem
from core.routing.solution import Route

_EPS = 1e-9
_NEIGHBOURS = 12
_CACHE_LIMIT = 200_000

Order = list[int]


@dataclass
class _Priced:
    """A customer order with its load and best station-inserted route."""

    order: Order
    load: float
    cost: float
    route: Route


class RouteSearch:
    """Search state over a set of customer orders, with a cache of priced orders."""

    def __init__(self, problem: RoutingProblem, seed: int) -> None:
        self.problem = problem
        self.rng = random.Random(seed)
        self._cache: dict[tuple[int, ...], tuple[float, Route] | None] = {}

    def price(self, order: Order) -> _Priced | None:
        """Cost with stations of `order`, or None if no station choice makes it feasible."""
        load = float(sum(self.problem.demand[c] for c in order))
        key = tuple(order)
        if key not in self._cache:
            if len(self._cache) > _CACHE_LIMIT:
                self._cache.clear()
            self._cache[key] = self._insert(order, load, self.plain(order))
        found = self._cache[key]
        if found is None:
            return None
        return _Priced(order=list(order), load=load, cost=found[0], route=found[1])

    def _insert(self, order: Order, load: float, plain: float) -> tuple[float, Route] | None:
        p = self.problem
        used, prev = 0.0, 0
        for node in [*order, 0]:
            used += p.energy_fixed_wh[prev, node] + p.energy_per_kg_wh[prev, node] * load
            load -= p.demand[node]
            prev = node
        if used <= p.energy_limit_wh:
            return plain, tuple(order)
        found = insert_stations(p, order)
        return None if found is None else (found.cost, found.route)

    def plain(self, order: Order) -> float:
        cost = self.problem.cost
        total, prev = 0.0, 0
        for node in order:
            total += cost[prev, node]
            prev = node
        return float(total + cost[prev, 0])

    def improve(self, orders: list[Order], deadline: float) -> list[_Priced]:
        """Local search from `orders` (each must be feasible), then kicks until `deadline`."""
        priced = [self.price(o) for o in orders if o]
        if any(r is None for r in priced):
            raise ValueError("improve() needs feasible starting orders")
        current = [r for r in priced if r is not None]
        current = self._descend(current, deadline)
        best = current
        best_cost = _total(best)
        while time.monotonic() < deadline:
            trial = self._descend(self._kick(best), deadline)
            if _total(trial) < best_cost - _EPS:
                best, best_cost = trial, _total(trial)
        return best

    def _kick(self, routes: list[_Priced]) -> list[_Priced]:
        """Move a few random customers to random feasible positions."""
        current = [_Priced(list(r.order), r.load, r.cost, r.route) for r in routes]
        customers = [c for r in current for c in r.order]
        for _ in range(min(3, len(customers))):
            c = self.rng.choice(customers)
            src = next(i for i, r in enumerate(current) if c in r.order)
            dst = self.rng.randrange(len(current))
            order_src = [x for x in current[src].order if x != c]
            base = order_src if dst == src else current[dst].order
            pos = self.rng.randrange(len(base) + 1)
            order_dst = [*base[:pos], c, *base[pos:]]
            if dst == src:
                new = self.price(order_dst)
                if new is not None:
                    current[src] = new
                continue
            a, b = self.price(order_src), self.price(order_dst)
            if b is None or b.load > self.problem.capacity or (order_src and a is None):
                continue
            current[dst] = b
            if order_src and a is not None:
                current[src] = a
            else:
                current.pop(src)
        return current

    def _descend(self, routes: list[_Priced], deadline: float) -> list[_Priced]:
        customers = [c for r in routes for c in r.order]
        near = self._neighbours(customers)
        improved = True
        while improved and time.monotonic() < deadline:
            improved = False
            where = {c: i for i, r in enumerate(routes) for c in r.order}
            self.rng.shuffle(customers)
            for u in customers:
                if time.monotonic() >= deadline:
                    break
                for v in near[u]:
                    ru, rv = where[u], where[v]
                    for new_u, new_v in self._moves(
                        routes[ru].order, routes[rv].order, u, v, ru == rv
                    ):
                        if self._try(routes, ru, rv, new_u, new_v):
                            improved = True
                            where = {c: i for i, r in enumerate(routes) for c in r.order}
                            break
                    else:
                        continue
                    break
        return routes

    def _try(
        self, routes: list[_Priced], ru: int, rv: int, new_u: Order, new_v: Order | None
    ) -> bool:
        """Apply the move if it lowers the true cost; `new_v` is None for intra-route moves."""
        p = self.problem
        old = routes[ru].cost + (0.0 if new_v is None else routes[rv].cost)
        plain_new = self.plain(new_u) + (0.0 if new_v is None else self.plain(new_v))
        if plain_new >= old - _EPS:
            return False
        if new_v is not None:
            for order in (new_u, new_v):
                if float(sum(p.demand[c] for c in order)) > p.capacity:
                    return False
        a = self.price(new_u) if new_u else None
        if new_u and a is None:
            return False
        b = None
        if new_v is not None and new_v:
            b = self.price(new_v)
            if b is None:
                return False
        new = (a.cost if a else 0.0) + (b.cost if b else 0.0)
        if new >= old - _EPS:
            return False
        replaced = [x for x in (a, b) if x is not None]
        keep = [r for i, r in enumerate(routes) if i not in (ru, rv)]
        routes[:] = keep + replaced
        return True

    def _moves(
        self, ou: Order, ov: Order, u: int, v: int, same: bool
    ) -> Iterator[tuple[Order, Order | None]]:
        """Candidate orders making u and v adjacent: (new order of u's route, of v's route)."""
        i, j = ou.index(u), ov.index(v)
        if same:
            yield from ((o, None) for o in _intra(ou, i, j))
            return
        # relocate u (or a segment starting at u) before or after v, possibly reversed
        for length in (1, 2, 3):
            seg = ou[i : i + length]
            if len(seg) < length:
                break
            rest = ou[:i] + ou[i + length :]
            for s in (seg, seg[::-1]) if length > 1 else (seg,):
                yield rest, ov[: j + 1] + s + ov[j + 1 :]
                yield rest, ov[:j] + s + ov[j:]
        # exchange u and v
        yield [*ou[:i], v, *ou[i + 1 :]], [*ov[:j], u, *ov[j + 1 :]]
        # 2-opt*: u then v's tail, v's head then u's tail; and the mirrored pairing
        yield ou[: i + 1] + ov[j:], ov[:j] + ou[i + 1 :]
        yield ou[: i + 1] + ov[: j + 1][::-1], ou[i + 1 :][::-1] + ov[j + 1 :]

    def _neighbours(self, customers: list[int]) -> dict[int, list[int]]:
        if len(customers) < 2:
            return {c: [] for c in customers}
        idx = np.array(customers, dtype=np.intp)
        sub = self.problem.cost[np.ix_(idx, idx)] + self.problem.cost[np.ix_(idx, idx)].T
        np.fill_diagonal(sub, np.inf)
        k = min(_NEIGHBOURS, len(customers) - 1)
        nearest = np.argsort(sub, axis=1)[:, :k]
        return {int(c): [int(idx[x]) for x in nearest[n]] for n, c in enumerate(idx)}


def _intra(order: Order, i: int, j: int) -> Iterator[Order]:
    """Intra-route moves that bring positions i and j together."""
    if i == j:
        return
    rest = order[:i] + order[i + 1 :]
    k = rest.index(order[j])
    yield [*rest[: k + 1], order[i], *rest[k + 1 :]]
    yield [*rest[:k], order[i], *rest[k:]]
    lo, hi = min(i, j), max(i, j)
    yield order[: lo + 1] + order[lo + 1 : hi + 1][::-1] + order[hi + 1 :]
    swapped = list(order)
    swapped[i], swapped[j] = swapped[j], swapped[i]
    yield swapped


def _total(routes: list[_Priced]) -> float:
    return float(sum(r.cost for r in routes))
