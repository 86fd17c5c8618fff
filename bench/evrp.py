"""Benchmark of the sequencing engine on the CEC 2020 EVRP instances (../shared/evrp).

    python -m bench.evrp                       # every instance, default budgets
    python -m bench.evrp --only E-n22-k4 E-n51-k5 --budget 10 --methods hybrid savings

Prints, per instance and method: cost, gap to the best known cost (README table), wall time
and the verdict of bench/evrp_check.py, which re-checks the solution from the file alone.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from bench.evrp_check import check_solution
from bench.evrp_read import read_evrp
from core.routing.engine import DEFAULT_METHOD, METHODS, solve

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "evrp"

BEST_KNOWN = {
    "E-n22-k4": 384.678,
    "E-n23-k3": 571.947,
    "E-n30-k3": 509.470,
    "E-n33-k4": 840.146,
    "E-n51-k5": 529.901,
    "E-n76-k7": 692.641,
    "E-n101-k8": 839.290,
    "X-n143-k7": 16028.06,
    "X-n214-k11": 11323.56,
    "X-n351-k40": 27064.88,
    "X-n459-k26": 25370.81,
    "X-n573-k30": 52181.51,
    "X-n685-k75": 71345.41,
    "X-n749-k98": 81002.02,
    "X-n819-k171": 164289.96,
    "X-n916-k207": 341649.91,
    "X-n1001-k43": 77476.36,
}


def run(name: str, method: str, budget_s: float, seed: int) -> tuple[float, float, float, bool]:
    """(cost, gap %, seconds, feasible) of one solve, checked independently."""
    instance = read_evrp(DATA / f"{name}.evrp")
    problem, ids = instance.to_problem()
    start = time.monotonic()
    solution = solve(problem, method=method, time_budget_s=budget_s, seed=seed)
    seconds = time.monotonic() - start
    routes = [[ids[0], *(ids[n] for n in route), ids[0]] for route in solution.routes]
    check = check_solution(instance, routes)
    if solution.unserved:
        check = check.__class__(False, check.cost, (*check.errors, "unserved customers"))
    gap = 100.0 * (check.cost / BEST_KNOWN[name] - 1.0)
    return check.cost, gap, seconds, check.feasible


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="*", default=None, help="instance names")
    parser.add_argument(
        "--methods", nargs="*", default=[DEFAULT_METHOD, "savings"], choices=METHODS
    )
    parser.add_argument(
        "--budget",
        type=float,
        default=None,
        help="seconds per solve (default: 9 for E, 110 for X instances)",
    )
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    names = args.only or sorted(BEST_KNOWN, key=lambda n: (n[0], int(n.split("-")[1][1:])))
    gaps: dict[tuple[str, str], list[float]] = {}
    print(
        f"{'instance':<13}"
        + "".join(f" | {m + ' cost':>16} {'gap %':>7} {'s':>6} {'ok':>3}" for m in args.methods)
    )
    for name in names:
        budget = args.budget if args.budget is not None else (9.0 if name[0] == "E" else 110.0)
        row = f"{name:<13}"
        for method in args.methods:
            cost, gap, seconds, ok = run(name, method, budget, args.seed)
            gaps.setdefault((name[0], method), []).append(gap)
            row += f" | {cost:>16.2f} {gap:>7.2f} {seconds:>6.1f} {'yes' if ok else 'NO':>3}"
        print(row, flush=True)
    for (family, method), values in sorted(gaps.items()):
        print(
            f"{family} instances, {method}: mean gap {statistics.mean(values):.2f} %, "
            f"max {max(values):.2f} % over {len(values)}"
        )


if __name__ == "__main__":
    main()
