"""Exact station insertion: feasible, and never worse than any single-station-per-gap choice."""

from __future__ import annotations

import itertools

from hypothesis import given, settings
from hypothesis import strategies as st

from core.routing.charging import insert_stations
from core.routing.solution import route_cost, route_violations
from tests.core.routing.instances import random_problem


def _brute_force(problem, order):  # type: ignore[no-untyped-def]
    """Best route choosing, per gap, no detour or one charging node."""
    options = [None, *problem.charge_nodes.tolist()]
    best = None
    for choice in itertools.product(options, repeat=len(order) + 1):
        route: list[int] = []
        for k, node in enumerate([*order, None]):
            if choice[k] is not None:
                route.append(choice[k])
            if node is not None:
                route.append(node)
        route = [n for i, n in enumerate(route) if not (n == 0 and i in (0, len(route) - 1))]
        if route_violations(problem, tuple(route)):
            continue
        cost = route_cost(problem, tuple(route))
        best = cost if best is None else min(best, cost)
    return best


@settings(max_examples=25, deadline=None, derandomize=True)
@given(
    seed=st.integers(0, 10_000), length=st.integers(1, 3), load_factor=st.sampled_from([0.0, 0.05])
)
def test_insertion_is_feasible_and_optimal(seed: int, length: int, load_factor: float) -> None:
    problem = random_problem(
        seed, customers=length, stations=3, load_factor=load_factor, limit=70.0
    )
    order = list(problem.customers)
    found = insert_stations(problem, order)
    best = _brute_force(problem, order)
    if found is None:
        assert best is None
        return
    assert route_violations(problem, found.route) == []
    assert abs(route_cost(problem, found.route) - found.cost) < 1e-9
    assert [n for n in found.route if n in order] == order
    if best is not None:
        assert found.cost <= best + 1e-9


def test_chains_stations_to_reach_a_far_customer() -> None:
    import numpy as np

    from core.routing.problem import RoutingProblem

    xy = np.array([[0.0, 0.0], [75.0, 0.0], [30.0, 0.0], [60.0, 0.0]])
    d = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1))
    problem = RoutingProblem(
        1,
        d,
        d,
        np.zeros_like(d),
        np.array([0.0, 1.0, 0.0, 0.0]),
        capacity=5.0,
        energy_limit_wh=35.0,
    )
    found = insert_stations(problem, [1])
    assert found is not None
    assert found.route == (2, 3, 1, 3, 2)
