"""The search for rich vehicle-routing problems (fleets, time windows, release times, multi-trip
with reloads at depots) stated as a `pyvrp.ProblemData`: the one entry point the dispatch layer
and `bench.mtvrptwr` share, so the benchmark measures what dispatch runs.

PyVRP 0.14's solver is an iterated local search with late-acceptance hill climbing. On the
multi-trip instances with release times (bench.mtvrptwr) its defaults (a history of 300
solutions, 50 granular neighbours) do well on clustered customers but, for budgets of seconds,
let the current solution drift far from the best on scattered ones. The search here runs the
solver in phases on one budget, each result kept only if feasible and cheaper:

1. PyVRP exactly as `pyvrp.solve` runs it, same seed, for 40 % of the budget: what PyVRP alone
   would have found by then is the floor;
2. an exploration run from a new random start with a history of 50 and 25 neighbours (more
   iterations per second, less drift), for 25 %;
3. intensification: four short runs with those settings, each from the best solution so far,
   its trips first dealt to the vehicles anew (`vrp_trips.reassign_trips`: the same trips and
   cost, the schedules' slack elsewhere).

Every phase ends at its share of one monotonic deadline (and, for reproducible tests, of an
optional iteration cap), so the whole search honours `budget_s`. The settings were measured in
bench.mtvrptwr (README).
"""

from __future__ import annotations

import random
import time
from dataclasses import dataclass
from enum import Enum

import pyvrp
from pyvrp.IteratedLocalSearch import IteratedLocalSearchParams
from pyvrp.search import NeighbourhoodParams

from core.routing.vrp_trips import reassign_trips

# Late-acceptance history of our phases (PyVRP's default is 300).
HISTORY_LENGTH = 50
# Granular neighbourhood per client of our phases (PyVRP's default is 50): half the moves to
# evaluate, 2.3 times the iterations per CPU second on R210R0.5.
NUM_NEIGHBOURS = 25


class _Start(Enum):
    """Where a phase starts."""

    RANDOM = "random"  # PyVRP's own construction
    BEST = "best"  # the best solution so far, its trips dealt to the vehicles anew


@dataclass(frozen=True)
class _Phase:
    """One PyVRP run of the search: its share of the budget, its parameters, its start."""

    share: float
    params: pyvrp.SolveParams
    start: _Start


_PYVRP = pyvrp.SolveParams()
_OURS = pyvrp.SolveParams(
    ils=IteratedLocalSearchParams(history_length=HISTORY_LENGTH),
    neighbourhood=NeighbourhoodParams(num_neighbours=NUM_NEIGHBOURS),
)
_INTENSIFICATION_PHASES = 4
# The phases in order; their shares sum to 1.
_PHASES = (
    _Phase(0.4, _PYVRP, _Start.RANDOM),
    _Phase(0.25, _OURS, _Start.RANDOM),
    *[_Phase(0.35 / _INTENSIFICATION_PHASES, _OURS, _Start.BEST)] * _INTENSIFICATION_PHASES,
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


def _run(
    data: pyvrp.ProblemData,
    stop: _Stop,
    seed: int,
    params: pyvrp.SolveParams,
    start: pyvrp.Solution | None,
) -> pyvrp.Solution:
    """One PyVRP run from `start` (PyVRP builds a random one when None)."""
    result = pyvrp.solve(
        data,
        stop=stop,
        seed=seed,
        collect_stats=False,
        display=False,
        params=params,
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
    for index, phase in enumerate(_PHASES):
        elapsed_share += phase.share
        deadline = start + elapsed_share * budget_s
        if best is not None and time.monotonic() >= deadline:
            continue
        cap = None if max_iterations is None else max(1, round(phase.share * max_iterations))
        origin = None
        if phase.start is _Start.BEST and best is not None:
            dealt = reassign_trips(data, best, rng)
            origin = best if dealt is None else dealt
        candidate = _run(data, _Stop(deadline, cap), seed + index, phase.params, origin)
        if best is None or _better(data, candidate, best):
            best = candidate
    assert best is not None  # the first phase always runs
    return best
