"""Routing benchmark with known optima: the 27 MTVRPTWR instances of ../shared/mtvrptwr.

    python -m bench.mtvrptwr                                  # every instance, 30 s each
    python -m bench.mtvrptwr --budget-s 10 --instances R201R0.5 C201R0.5 --seed 1
    python -m bench.mtvrptwr --budget-s 600 --max-iterations 20000  # machine-independent

For each instance, `search_vrp` (ours, what dispatch runs) and PyVRP alone (`pyvrp.solve`, the
same wall-clock budget and seed) side by side: cost, the proven optimum of the `.sol` file and
the gap of each, then mean and max gaps. Every solution is checked twice: PyVRP's own
`is_feasible`, and `bench.mtvrptwr_read.check_solution`, which re-reads the instance with its own
parser and recomputes windows, release times, loads and the DIMACS cost (it must equal PyVRP's
distance). With `--max-iterations N` both solvers also stop after N iterations (ours: N of
its PyVRP backbone, plus its side runs), which compares them independently of the machine's
load as long as the cap, not the clock, ends the runs. Exits 1 if a solution fails a check;
prints a note and exits 0 without the data.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import pyvrp
from pyvrp.stop import MaxIterations, MaxRuntime, MultipleCriteria, StoppingCriterion

from bench.mtvrptwr_read import check_solution, read_instance, read_known_solution, split_trips
from core.routing.vrp_search import search_vrp

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "mtvrptwr"

# (data, budget_s, seed, max_iterations) -> solution
Solver = Callable[[pyvrp.ProblemData, float, int, int | None], pyvrp.Solution]


def pyvrp_alone(
    data: pyvrp.ProblemData, budget_s: float, seed: int, max_iterations: int | None
) -> pyvrp.Solution:
    """The reference: PyVRP's default solver, nothing around it."""
    stop: StoppingCriterion = MaxRuntime(budget_s)
    if max_iterations is not None:
        stop = MultipleCriteria([stop, MaxIterations(max_iterations)])
    return pyvrp.solve(data, stop=stop, seed=seed, collect_stats=False, display=False).best


def ours(
    data: pyvrp.ProblemData, budget_s: float, seed: int, max_iterations: int | None
) -> pyvrp.Solution:
    """What dispatch runs."""
    return search_vrp(data, budget_s, seed, max_iterations=max_iterations)


SOLVERS: dict[str, Solver] = {"ours": ours, "pyvrp": pyvrp_alone}


@dataclass(frozen=True)
class Outcome:
    """One solve of one instance, judged twice."""

    cost: int
    gap_pct: float
    seconds: float
    ok: bool
    problems: tuple[str, ...]


def trips_of(
    data: pyvrp.ProblemData, solution: pyvrp.Solution
) -> tuple[tuple[tuple[int, ...], ...], ...]:
    """The solution as trips per vehicle in `.sol` numbering (customer = PyVRP location)."""
    vehicles = []
    for route in solution.routes():
        visits = [
            data.client(activity.idx).location if activity.is_client() else 0
            for activity in route.schedule()
        ]
        vehicles.append(split_trips(visits))
    return tuple(vehicles)


def judge(path: Path, data: pyvrp.ProblemData, solution: pyvrp.Solution, seconds: float) -> Outcome:
    """Gap to the `.sol` cost and both feasibility verdicts of one solution."""
    known = read_known_solution(path.with_suffix(".sol"))
    check = check_solution(read_instance(path), trips_of(data, solution))
    problems = list(check.errors)
    if not solution.is_feasible():
        problems.append("PyVRP: infeasible")
    if check.cost != solution.distance():
        problems.append(f"cost {check.cost} recomputed, PyVRP says {solution.distance()}")
    gap = 100.0 * (check.cost / known.cost - 1.0)
    return Outcome(check.cost, gap, seconds, not problems, tuple(problems))


def run(
    path: Path, solver: Solver, budget_s: float, seed: int, max_iterations: int | None
) -> Outcome:
    """Load `path` as PyVRP does (DIMACS rounding), solve it, judge the result."""
    data = pyvrp.read(path, round_func="dimacs")
    start = time.monotonic()
    solution = solver(data, budget_s, seed, max_iterations)
    return judge(path, data, solution, time.monotonic() - start)


def instances(names: Sequence[str] | None) -> list[Path]:
    """The instance files to run, in the README's order (C, R, RC)."""
    paths = sorted(DATA.glob("*.vrp"))
    if names:
        wanted = set(names)
        paths = [p for p in paths if p.stem in wanted]
        missing = wanted - {p.stem for p in paths}
        if missing:
            raise SystemExit(f"unknown instances: {', '.join(sorted(missing))}")
    return paths


def main(argv: Sequence[str] | None = None) -> int:
    """Run the table; 0 when every solution passed both checks."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget-s", type=float, default=30.0, help="seconds per solve")
    parser.add_argument("--instances", nargs="*", default=None, help="names, e.g. R201R0.5")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--max-iterations", type=int, default=None, help="iteration cap of both solvers as well"
    )
    args = parser.parse_args(argv)
    if not DATA.is_dir():
        print(f"no data at {DATA.resolve()}: nothing to run")
        return 0
    paths = instances(args.instances)
    cap = "" if args.max_iterations is None else f", at most {args.max_iterations} iterations"
    print(f"budget {args.budget_s:g} s per solve{cap}, seed {args.seed}; gaps to the proven optima")
    print(
        f"{'instance':<10} {'optimum':>7} | {'ours':>6} {'gap %':>6} {'s':>5} "
        f"| {'pyvrp':>6} {'gap %':>6} {'s':>5} | ok"
    )
    gaps: dict[str, list[float]] = {name: [] for name in SOLVERS}
    worse = []
    failures = []
    for path in paths:
        known = read_known_solution(path.with_suffix(".sol"))
        optimum = f"{known.cost}{'' if known.optimal else '*'}"
        outcome = {
            name: run(path, solver, args.budget_s, args.seed, args.max_iterations)
            for name, solver in SOLVERS.items()
        }
        for name, result in outcome.items():
            gaps[name].append(result.gap_pct)
            failures.extend(f"{path.stem} {name}: {p}" for p in result.problems)
        if outcome["ours"].cost > outcome["pyvrp"].cost:
            worse.append(path.stem)
        ours, ref = outcome["ours"], outcome["pyvrp"]
        ok = "yes" if ours.ok and ref.ok else "NO"
        print(
            f"{path.stem:<10} {optimum:>7} | {ours.cost:>6} {ours.gap_pct:>6.2f} "
            f"{ours.seconds:>5.1f} | {ref.cost:>6} {ref.gap_pct:>6.2f} {ref.seconds:>5.1f} | {ok}",
            flush=True,
        )
    for name, values in gaps.items():
        worst = max(range(len(values)), key=values.__getitem__)
        print(
            f"{name:<6} mean gap {statistics.mean(values):.2f} %, max {values[worst]:.2f} % "
            f"({paths[worst].stem}) over {len(values)} instances"
        )
    print(f"ours costlier than PyVRP alone on: {', '.join(worse) or 'none'}")
    print("* best known, not proven optimal")
    for failure in failures:
        print(f"CHECK FAILED {failure}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
