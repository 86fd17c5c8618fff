"""The search for rich vehicle-routing problems (fleets, time windows, release times, multi-trip
with reloads at depots) stated as a `pyvrp.ProblemData`: the one entry point the dispatch layer
and `bench.mtvrptwr` share, so the benchmark measures what dispatch runs.
"""

from __future__ import annotations

import pyvrp
from pyvrp.stop import MaxRuntime


def search_vrp(data: pyvrp.ProblemData, budget_s: float, seed: int = 0) -> pyvrp.Solution:
    """The best solution found for `data` within `budget_s` seconds of the monotonic clock."""
    if not budget_s > 0:
        raise ValueError("budget_s must be > 0")
    result = pyvrp.solve(
        data, stop=MaxRuntime(budget_s), seed=seed, collect_stats=False, display=False
    )
    return result.best
