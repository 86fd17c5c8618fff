"""The search for rich vehicle-routing problems (fleets, time windows, release times, multi-trip
with reloads at depots) stated as a `pyvrp.ProblemData`: the one entry point the dispatch layer
and `bench.mtvrptwr` share, so the benchmark measures what dispatch runs.

PyVRP 0.14's solver is an iterated local search with late-acceptance hill climbing. On the
multi-trip instances with release times (bench.mtvrptwr) its default history of 300 solutions
accepts too much for budgets of seconds: the current solution drifts far from the best and most
of the budget goes to solutions that cannot become a new best. The search here runs the same
solver in phases sharing one budget:

1. exploration: a run with a shorter late-acceptance history and a narrower granular
   neighbourhood (more iterations per second), from PyVRP's random start;
2. intensification: fresh runs (each its own random stream) from the best solution so far,
   its trips first dealt to the vehicles anew (`vrp_trips.reassign_trips`, same cost, the
   schedules' slack elsewhere), each result kept only if feasible and cheaper.

Every phase ends at its share of one monotonic deadline (and, for reproducible tests, of an
optional iteration cap), so the whole search honours `budget_s`. Measured in bench.mtvrptwr
(README): the shares and the history length were chosen there.
"""

from __future__ import annotations

import random
import time
from dataclasses import dataclass

import pyvrp
from pyvrp.IteratedLocalSearch import IteratedLocalSearchParams
from pyvrp.search import NeighbourhoodParams

from core.routing.vrp_trips import reassign_trips

# Late-acceptance history of every phase (PyVRP's default is 300).
HISTORY_LENGTH = 50
# Granular neighbourhood per client (PyVRP's default is 50): half the moves to evaluate, 2.3
# times the iterations per CPU second on R210R0.5, which pays more than the wider neighbourhood.
NUM_NEIGHBOURS = 25
# Share of the budget (and of the iteration cap) of the exploration phase.
EXPLORATION_SHARE = 0.3
# Number of intensification phases sharing the rest equally.
INTENSIFICATION_PHASES = 6
# Share of each phase, in order (they sum to 1).
_PHASE_SHARES = (
    EXPLORATION_SHARE,
    *[(1 - EXPLORATION_SHARE) / INTENSIFICATION_PHASES] * INTENSIFICATION_PHASES,
)


@dataclass
class _Stop:
    """A PyVRP stopping criterion: a monotonic deadline and an optional iteration cap."""

    deadline: float
    max_iterations: int | None = None
    iterations: int = 0

    def __call__(self, best_cost: int) -> bool:  # noqa: ARG002 (PyVRP passes it)
        """True once the deadline has passed or the cap is reached (PyVRP's protocol)."""
        if self.max_iterations is not None and self.iterations >= self.max_iterations:
            return True
        self.iterations += 1
        return time.monotonic() >= self.deadline


def _params() -> pyvrp.SolveParams:
    """Solver parameters of every phase."""
    return pyvrp.SolveParams(
        ils=IteratedLocalSearchParams(history_length=HISTORY_LENGTH),
        neighbourhood=NeighbourhoodParams(num_neighbours=NUM_NEIGHBOURS),
    )


def _run(
    data: pyvrp.ProblemData, stop: _Stop, seed: int, start: pyvrp.Solution | None
) -> pyvrp.Solution:
    """One PyVRP run from `start` (PyVRP builds a random one when None)."""
    result = pyvrp.solve(
        data,
        stop=stop,
        seed=seed,
        collect_stats=False,
        display=False,
        params=_params(),
        initial_solution=start,
    )
    return result.best


def _better(data: pyvrp.ProblemData, candidate: pyvrp.Solution, incumbent: pyvrp.Solution) -> bool:
    """Whether `candidate` should replace `incumbent`: feasible first, then a lower objective.

    The objective is PyVRP's own (distance, duration, fixed vehicle, overtime and prize costs),
    so whatever dispatch states in `data` is what the phases compete on.
    """
    if candidate.is_feasible() != incumbent.is_feasible():
        return candidate.is_feasible()
    objective = pyvrp.CostEvaluator([0.0] * data.num_load_dimensions, 0.0, 0.0)
    return objective.penalised_cost(candidate) < objective.penalised_cost(incumbent)


def search_vrp(
    data: pyvrp.ProblemData,
    budget_s: float,
    seed: int = 0,
    *,
    max_iterations: int | None = None,
) -> pyvrp.Solution:
    """The best solution found for `data` within `budget_s` seconds of the monotonic clock.

    `max_iterations` caps the total number of solver iterations as well (split between the
    phases as the budget is), which makes a run independent of the machine's speed: tests and
    development comparisons use it, dispatch does not.
    """
    if not budget_s > 0:
        raise ValueError("budget_s must be > 0")
    if max_iterations is not None and max_iterations < 1:
        raise ValueError("max_iterations must be >= 1")
    start = time.monotonic()
    rng = random.Random(seed)
    best: pyvrp.Solution | None = None
    elapsed_share = 0.0
    for phase, share in enumerate(_PHASE_SHARES):
        elapsed_share += share
        deadline = start + elapsed_share * budget_s
        if best is not None and time.monotonic() >= deadline:
            continue
        cap = None if max_iterations is None else max(1, round(share * max_iterations))
        origin = best
        if best is not None:
            dealt = reassign_trips(data, best, rng)
            origin = best if dealt is None else dealt
        candidate = _run(data, _Stop(deadline, cap), seed + phase, origin)
        if best is None or _better(data, candidate, best):
            best = candidate
    assert best is not None  # the first phase always runs
    return best
