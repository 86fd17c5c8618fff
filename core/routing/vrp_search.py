"""The search for rich vehicle-routing problems (fleets, time windows, release times, multi-trip
with reloads at depots) stated as a `pyvrp.ProblemData`: the one entry point the dispatch layer
and `bench.mtvrptwr` share, so the benchmark measures what dispatch runs.

PyVRP 0.14's solver is an iterated local search (ILS) with late-acceptance hill climbing. The
search here keeps that solver, built exactly as `pyvrp.solve` builds it (same seed, same
parameters), as its backbone for the whole budget, and adds side runs that cannot change the
backbone's trajectory:

- the backbone is PyVRP's own `IteratedLocalSearch` loop, driven through its public stopping
  criterion and callbacks; after n iterations its best solution is exactly what
  `pyvrp.solve(..., stop=MaxIterations(n))` returns with the same seed (a test checks it);
- at 40, 55, 70 and 85 % of the budget, the stopping criterion pauses the backbone for a side
  run: a short ILS with its own random stream and penalty manager, a late-acceptance history
  of 50 and 25 granular neighbours (PyVRP: 300 and 50), from the best solution so far with its
  trips dealt to the vehicles anew (`vrp_trips.reassign_trips`: the same trips and cost, the
  schedules' slack elsewhere);
- the answer is the best of the backbone's best and the side runs' results (feasible first).

So at an equal number of backbone iterations the answer is never costlier than PyVRP alone,
by construction. On a wall clock the side runs take `SIDE_SHARE` of the budget from the
backbone: the answer is never costlier than PyVRP alone at (1 - SIDE_SHARE) of the budget, and
the side runs have to earn the rest (bench.mtvrptwr, README).
"""

from __future__ import annotations

import random
import time
from dataclasses import dataclass, field

import pyvrp
from pyvrp import IteratedLocalSearch, PenaltyManager, RandomNumberGenerator, Solution
from pyvrp.IteratedLocalSearch import IteratedLocalSearchCallbacks, IteratedLocalSearchParams
from pyvrp.search import LocalSearch, NeighbourhoodParams, PerturbationManager, compute_neighbours

from core.routing.vrp_trips import reassign_trips

# Late-acceptance history of the side runs (PyVRP's default is 300).
HISTORY_LENGTH = 50
# Granular neighbourhood per client of the side runs (PyVRP's default is 50): half the moves to
# evaluate, 2.3 times the iterations per CPU second on R210R0.5.
NUM_NEIGHBOURS = 25
# Share of the budget the side runs take from the backbone, in total.
SIDE_SHARE = 0.25
# Where in the budget (share of it elapsed) each side run starts.
SIDE_RUN_AT = (0.4, 0.55, 0.7, 0.85)

_PYVRP = pyvrp.SolveParams()
_SIDE = pyvrp.SolveParams(
    ils=IteratedLocalSearchParams(history_length=HISTORY_LENGTH),
    neighbourhood=NeighbourhoodParams(num_neighbours=NUM_NEIGHBOURS),
)
_SIDE_RUN_SHARE = SIDE_SHARE / len(SIDE_RUN_AT)


def _backbone(
    data: pyvrp.ProblemData, seed: int, callbacks: IteratedLocalSearchCallbacks
) -> IteratedLocalSearch:
    """PyVRP's ILS exactly as `pyvrp.solve` (0.14.1) builds it with default parameters."""
    params = _PYVRP
    rng = RandomNumberGenerator(seed=seed)
    neighbours = compute_neighbours(data, params.neighbourhood)
    ls = LocalSearch(data, rng, neighbours, PerturbationManager(params.perturbation))
    for op in params.operators:
        if op.supports(data):
            ls.add_operator(op(data))
    pm = PenaltyManager(params.penalty.midpoint_penalties(data), params.penalty)
    init = ls(Solution.make_random(data, rng), pm.max_cost_evaluator(), exhaustive=True)
    ils_params = IteratedLocalSearchParams(
        num_iters_no_improvement=params.ils.num_iters_no_improvement,
        history_length=params.ils.history_length,
        exhaustive_on_best=params.ils.exhaustive_on_best,
        callbacks=callbacks,
    )
    return IteratedLocalSearch(data, pm, ls, init, ils_params)


@dataclass
class _Stop:
    """A PyVRP stopping criterion: a monotonic deadline and an optional iteration cap.

    Like `pyvrp.stop.MaxIterations`, a cap of n lets exactly n iterations run.
    """

    deadline: float
    max_iterations: int | None = None
    calls: int = 0

    def __call__(self, best_cost: int) -> bool:  # noqa: ARG002 (PyVRP passes it)
        """True once the deadline has passed or the cap is reached (PyVRP's protocol)."""
        self.calls += 1
        if self.max_iterations is not None and self.calls > self.max_iterations:
            return True
        return time.monotonic() >= self.deadline


def _run(data: pyvrp.ProblemData, stop: _Stop, seed: int, start: pyvrp.Solution) -> pyvrp.Solution:
    """One side run from `start`: its own random stream and penalties, the side parameters."""
    result = pyvrp.solve(
        data,
        stop=stop,
        seed=seed,
        collect_stats=False,
        display=False,
        params=_SIDE,
        initial_solution=start,
    )
    return result.best


def _better(data: pyvrp.ProblemData, candidate: pyvrp.Solution, incumbent: pyvrp.Solution) -> bool:
    """Whether `candidate` should replace `incumbent`: feasible first, then a lower objective.

    The objective is PyVRP's own (distance, duration, fixed vehicle, overtime and prize costs),
    so whatever dispatch states in `data` is what the runs compete on.
    """
    if candidate.is_feasible() != incumbent.is_feasible():
        return candidate.is_feasible()
    objective = pyvrp.CostEvaluator([0.0] * data.num_load_dimensions, 0.0, 0.0)
    return objective.penalised_cost(candidate) < objective.penalised_cost(incumbent)


@dataclass
class _Search(IteratedLocalSearchCallbacks):
    """The backbone's stopping criterion and callbacks: side runs between its iterations.

    It only reads the backbone's solutions (immutable) and never touches its random stream,
    local search or penalty manager, so the backbone's trajectory stays PyVRP's.
    """

    data: pyvrp.ProblemData
    seed: int
    start: float
    budget_s: float
    max_iterations: int | None
    stop: _Stop
    best: pyvrp.Solution | None = None  # the best of the backbone and the side runs
    side_runs: int = 0
    rng: random.Random = field(default_factory=random.Random)

    def on_start(self, ils: IteratedLocalSearch) -> None:
        """The backbone's initial solution is its first best."""
        self._offer(ils.initial_solution)

    def on_best(self, best: pyvrp.Solution) -> None:
        """Every new best of the backbone competes for the answer."""
        self._offer(best)

    def __call__(self, best_cost: int) -> bool:
        """The backbone's stopping criterion; runs a side run first when one is due."""
        if self.side_runs < len(SIDE_RUN_AT) and self._progress() >= SIDE_RUN_AT[self.side_runs]:
            self._side_run()
        return self.stop(best_cost)

    def _progress(self) -> float:
        """Share of the search done: backbone iterations when capped, else the clock."""
        if self.max_iterations is not None:
            return self.stop.calls / self.max_iterations
        return (time.monotonic() - self.start) / self.budget_s

    def _side_run(self) -> None:
        """A short ILS from the best so far, its trips dealt anew; kept if better."""
        self.side_runs += 1
        assert self.best is not None  # on_start has run
        dealt = reassign_trips(self.data, self.best, self.rng)
        origin = self.best if dealt is None else dealt
        deadline = min(self.stop.deadline, time.monotonic() + _SIDE_RUN_SHARE * self.budget_s)
        cap = None
        if self.max_iterations is not None:
            cap = max(1, round(_SIDE_RUN_SHARE * self.max_iterations))
        self._offer(_run(self.data, _Stop(deadline, cap), self.seed + self.side_runs, origin))

    def _offer(self, candidate: pyvrp.Solution) -> None:
        if self.best is None or _better(self.data, candidate, self.best):
            self.best = candidate


def search_vrp(
    data: pyvrp.ProblemData,
    budget_s: float,
    seed: int = 0,
    *,
    max_iterations: int | None = None,
) -> pyvrp.Solution:
    """The best solution found for `data` within `budget_s` seconds of the monotonic clock.

    `max_iterations` caps the backbone's iterations as well (each side run gets its share of
    the cap, as it does of the budget), which makes a run independent of the machine's speed:
    tests and development comparisons use it, dispatch does not.
    """
    if not budget_s > 0:
        raise ValueError("budget_s must be > 0")
    if max_iterations is not None and max_iterations < 1:
        raise ValueError("max_iterations must be >= 1")
    start = time.monotonic()
    search = _Search(
        data,
        seed,
        start,
        budget_s,
        max_iterations,
        _Stop(start + budget_s, max_iterations),
        rng=random.Random(seed),
    )
    backbone = _backbone(data, seed, search).run(search, collect_stats=False, display=False)
    search._offer(backbone.best)
    assert search.best is not None  # on_start has run
    return search.best
