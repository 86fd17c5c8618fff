"""Route structure from PyVRP's CVRP solver, which ignores the battery.

PyVRP (hybrid genetic search, C++) finds near-optimal capacitated routes far faster than any
Python search could; charging is added afterwards by exact station insertion and repaired by
the local search. Costs and demands are scaled to the integers PyVRP works in: demands are
rounded up and the capacity down, so a route PyVRP deems feasible is feasible here.
"""

from __future__ import annotations

import math

import numpy as np
import pyvrp
from pyvrp.stop import MaxRuntime

from core.routing.problem import RoutingProblem

_COST_RESOLUTION = 1_000_000
_DEMAND_RESOLUTION = 10_000


def cvrp_routes(
    problem: RoutingProblem, customers: list[int], time_s: float, seed: int
) -> list[list[int]]:
    """Customer orders of PyVRP's best capacity-feasible solution over `customers`."""
    if not customers:
        return []
    nodes = [0, *customers]
    sub = problem.cost[np.ix_(nodes, nodes)]
    scale = _COST_RESOLUTION / max(float(sub.max()), 1e-12)
    distances = np.rint(sub * scale).astype(np.int64)
    demand_scale = _DEMAND_RESOLUTION / problem.capacity
    locations = [pyvrp.Location(x=0, y=0) for _ in nodes]
    clients = [
        pyvrp.Client(location=i, delivery=[math.ceil(problem.demand[node] * demand_scale - 1e-9)])
        for i, node in enumerate(nodes[1:], start=1)
    ]
    vehicle = pyvrp.VehicleType(num_available=len(customers), capacity=[_DEMAND_RESOLUTION])
    data = pyvrp.ProblemData(
        locations=locations,
        clients=clients,
        depots=[pyvrp.Depot(location=0)],
        vehicle_types=[vehicle],
        distance_matrices=[distances],  # type: ignore[list-item]
        duration_matrices=[np.zeros_like(distances)],  # type: ignore[list-item]
        groups=[],
        shipments=[],
    )
    result = pyvrp.solve(
        data, stop=MaxRuntime(max(time_s, 0.01)), seed=seed, collect_stats=False, display=False
    )
    return [
        [nodes[1 + activity.idx] for activity in route if activity.is_client()]
        for route in result.best.routes()
    ]
