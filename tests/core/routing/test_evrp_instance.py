"""E-n22-k4 from the CEC 2020 set, solved briefly and checked by bench/evrp_check.py."""

from __future__ import annotations

from pathlib import Path

import pytest

from bench.evrp_check import check_solution
from bench.evrp_read import read_evrp
from core.routing.engine import solve

INSTANCE = Path(__file__).resolve().parents[3] / ".." / "shared" / "evrp" / "E-n22-k4.evrp"
BEST_KNOWN = 384.678


@pytest.mark.parametrize("method", ["hybrid", "savings"])
def test_e_n22_k4_is_feasible(method: str) -> None:
    if not INSTANCE.exists():
        pytest.skip(f"{INSTANCE} is not there")
    instance = read_evrp(INSTANCE)
    problem, ids = instance.to_problem()
    solution = solve(problem, method=method, time_budget_s=1.5, seed=0)
    assert solution.unserved == ()
    routes = [[ids[0], *(ids[n] for n in r), ids[0]] for r in solution.routes]
    check = check_solution(instance, routes)
    assert check.feasible, check.errors
    assert check.cost == pytest.approx(solution.cost)
    assert check.cost <= BEST_KNOWN * (1.03 if method == "hybrid" else 1.2)


def test_checker_rejects_broken_solutions() -> None:
    if not INSTANCE.exists():
        pytest.skip(f"{INSTANCE} is not there")
    instance = read_evrp(INSTANCE)
    depot = instance.depot
    everyone = [depot, *instance.customers, depot]
    check = check_solution(instance, [everyone])
    assert not check.feasible
    assert any("capacity" in e for e in check.errors)
    assert any("energy" in e for e in check.errors)
    missing = check_solution(instance, [[depot, instance.customers[0], depot]])
    assert any("never served" in e for e in missing.errors)
