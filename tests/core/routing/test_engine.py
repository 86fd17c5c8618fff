"""The engine on random instances: every customer served once or reported, limits kept."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core.model import PlanningTimeoutError
from core.routing.engine import METHODS, solve
from core.routing.problem import RoutingProblem
from core.routing.solution import UnservedReason, solution_violations
from tests.core.routing.instances import random_problem, recheck


@settings(max_examples=12, deadline=None, derandomize=True)
@given(
    seed=st.integers(0, 10_000),
    customers=st.integers(0, 12),
    stations=st.integers(0, 4),
    load_factor=st.sampled_from([0.0, 0.03]),
    method=st.sampled_from(METHODS),
)
def test_every_method_is_feasible(
    seed: int, customers: int, stations: int, load_factor: float, method: str
) -> None:
    problem = random_problem(seed, customers, stations, load_factor, limit=90.0)
    solution = solve(problem, method=method, time_budget_s=0.3, seed=seed)
    recheck(problem, solution)
    assert solution_violations(problem, solution) == []


def test_default_beats_savings_on_a_mid_size_instance() -> None:
    problem = random_problem(7, customers=40, stations=5, limit=120.0)
    default = solve(problem, time_budget_s=2.0, seed=1)
    savings = solve(problem, method="savings", time_budget_s=2.0, seed=1)
    recheck(problem, default)
    recheck(problem, savings)
    assert default.cost <= savings.cost + 1e-9


def test_unservable_customers_carry_reasons() -> None:
    xy = np.array([[0.0, 0.0], [10.0, 0.0], [500.0, 0.0], [0.0, 10.0]])
    d = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1))
    demand = np.array([0.0, 1.0, 1.0, 9.0])
    problem = RoutingProblem(3, d, d, np.zeros_like(d), demand, capacity=5.0, energy_limit_wh=100.0)
    solution = solve(problem, time_budget_s=0.5)
    assert {(u.node, u.reason) for u in solution.unserved} == {
        (2, UnservedReason.UNREACHABLE),
        (3, UnservedReason.PAYLOAD_TOO_HEAVY),
    }
    assert solution.routes == ((1,),)


def test_tiny_budget_raises_instead_of_a_partial_answer() -> None:
    problem = random_problem(3, customers=150, stations=6, limit=150.0)
    with pytest.raises(PlanningTimeoutError):
        solve(problem, method="savings", time_budget_s=1e-6)


def test_savings_is_deterministic() -> None:
    problem = random_problem(11, customers=25, stations=4, limit=90.0)
    first = solve(problem, method="savings", time_budget_s=0.3, seed=5)
    assert first == solve(problem, method="savings", time_budget_s=0.3, seed=5)
