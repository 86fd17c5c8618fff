"""The sequencing engine's entry point: a problem, a method, a time budget and a seed in, a
feasible solution out (or PlanningTimeoutError, never a partial answer).

Methods:
- "savings": the seed paper's Clarke-Wright savings with greedy station insertion.
- "local_search": the savings routes improved by this package's local search.
- "hybrid" (default): PyVRP's CVRP solver for the route structure, exact station insertion per
  route, then the local search on the true objective. It measured best on the CEC 2020 EVRP set
  (bench/evrp.py): near-zero gaps on the E instances, where the others are several % off.
"""

from __future__ import annotations

import time

from core.model import PlanningTimeoutError
from core.routing.charging import insert_stations
from core.routing.local_search import RouteSearch
from core.routing.problem import RoutingProblem
from core.routing.pyvrp_cvrp import cvrp_routes
from core.routing.reach import split_servable
from core.routing.savings import savings_routes
from core.routing.solution import EngineSolution, Route, route_cost

METHODS = ("hybrid", "local_search", "savings")
DEFAULT_METHOD = "hybrid"

_PYVRP_SHARE = 0.7
"""Share of the budget given to PyVRP in "hybrid"; the rest polishes with the local search."""


def solve(
    problem: RoutingProblem,
    method: str = DEFAULT_METHOD,
    time_budget_s: float = 5.0,
    seed: int = 0,
) -> EngineSolution:
    """Serve every servable customer in battery- and capacity-feasible routes."""
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; choose one of {METHODS}")
    if not time_budget_s > 0:
        raise ValueError("time_budget_s must be > 0")
    start = time.monotonic()
    deadline = start + time_budget_s
    customers, unserved = split_servable(problem)
    routes: list[Route]
    if method == "savings":
        routes = savings_routes(problem, customers)
        _check_deadline(deadline, time_budget_s)
    elif method == "local_search":
        orders = [_customers_of(problem, r) for r in savings_routes(problem, customers)]
        _check_deadline(deadline, time_budget_s)
        routes = _polish(problem, orders, deadline, seed)
    else:
        pyvrp_s = _PYVRP_SHARE * (deadline - time.monotonic())
        orders = cvrp_routes(problem, customers, pyvrp_s, seed)
        feasible = [piece for order in orders for piece in split_feasible(problem, order)]
        _check_deadline(deadline, time_budget_s)
        routes = _polish(problem, feasible, deadline, seed)
    routes = [r for r in routes if r]
    return EngineSolution(
        routes=tuple(routes),
        unserved=tuple(unserved),
        cost=float(sum(route_cost(problem, r) for r in routes)),
    )


def _check_deadline(deadline: float, budget_s: float) -> None:
    """The first feasible answer must arrive within the budget; later search stops itself."""
    if time.monotonic() > deadline:
        raise PlanningTimeoutError(f"no feasible routes within the budget of {budget_s:g} s")


def split_feasible(problem: RoutingProblem, order: list[int]) -> list[list[int]]:
    """Cut `order` into consecutive pieces each of which some station insertion makes
    feasible: the whole order when possible, else the longest feasible prefixes."""
    if insert_stations(problem, order) is not None:
        return [order]
    pieces: list[list[int]] = []
    start = 0
    while start < len(order):
        end = start + 1
        while end < len(order) and insert_stations(problem, order[start : end + 1]) is not None:
            end += 1
        pieces.append(order[start:end])
        start = end
    return pieces


def _polish(
    problem: RoutingProblem, orders: list[list[int]], deadline: float, seed: int
) -> list[Route]:
    search = RouteSearch(problem, seed)
    return [r.route for r in search.improve(orders, deadline)]


def _customers_of(problem: RoutingProblem, route: Route) -> list[int]:
    return [node for node in route if 1 <= node <= problem.num_customers]
