"""Small random instances and an independent re-check of engine routes, for the tests."""

from __future__ import annotations

import numpy as np

from core.routing.problem import RoutingProblem
from core.routing.solution import EngineSolution


def random_problem(
    seed: int, customers: int, stations: int, load_factor: float = 0.0, limit: float = 60.0
) -> RoutingProblem:
    """Points in a 100 x 100 square, depot in the middle; energy = distance (+ a load term)."""
    rng = np.random.default_rng(seed)
    xy = np.vstack(([50.0, 50.0], rng.uniform(0, 100, size=(customers + stations, 2))))
    distance = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1))
    demand = np.zeros(len(xy))
    demand[1 : 1 + customers] = rng.integers(1, 6, size=customers)
    return RoutingProblem(
        num_customers=customers,
        cost=distance,
        energy_fixed_wh=distance,
        energy_per_kg_wh=distance * load_factor,
        demand=demand,
        capacity=10.0,
        energy_limit_wh=limit,
    )


def recheck(problem: RoutingProblem, solution: EngineSolution) -> None:
    """Assert feasibility from the matrices alone, without the engine's own checker."""
    seen: list[int] = []
    for route in solution.routes:
        served = [n for n in route if 1 <= n <= problem.num_customers]
        seen += served
        load = sum(problem.demand[n] for n in served)
        assert load <= problem.capacity + 1e-9
        used, prev = 0.0, 0
        for node in (*route, 0):
            fixed, per_kg = problem.energy_fixed_wh, problem.energy_per_kg_wh
            used += fixed[prev, node] + per_kg[prev, node] * load
            assert used <= problem.energy_limit_wh + 1e-9, (route, node, used)
            if node == 0 or node > problem.num_customers:
                used = 0.0
            else:
                load -= problem.demand[node]
            prev = node
    seen += [u.node for u in solution.unserved]
    assert sorted(seen) == list(range(1, problem.num_customers + 1))
