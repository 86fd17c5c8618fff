"""An EVRP solution checker independent of core/routing: it reads only the instance's own
coordinates, demands and limits, and a solution as the file's node ids.

A solution is a list of routes, each a list of file ids starting and ending at the depot. It is
feasible when every customer appears exactly once, each route's demand fits the capacity, and
the energy (distance x consumption) flown since the last depot or station never exceeds the
energy capacity. The cost is the total Euclidean distance.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

from bench.evrp_read import EvrpInstance

_TOLERANCE = 1e-6


@dataclass(frozen=True)
class CheckResult:
    feasible: bool
    cost: float
    errors: tuple[str, ...]


def check_solution(instance: EvrpInstance, routes: list[list[int]]) -> CheckResult:
    errors: list[str] = []
    chargers = {instance.depot, *instance.stations}
    served: dict[int, int] = {}
    total = 0.0
    for n, route in enumerate(routes):
        if len(route) < 2 or route[0] != instance.depot or route[-1] != instance.depot:
            errors.append(f"route {n} does not start and end at the depot")
            continue
        load = sum(instance.demand[i] for i in route if i in instance.customers)
        if load > instance.capacity + _TOLERANCE:
            errors.append(f"route {n}: load {load} > capacity {instance.capacity}")
        battery = 0.0
        for a, b in itertools.pairwise(route):
            (xa, ya), (xb, yb) = instance.coords[a], instance.coords[b]
            step = math.hypot(xa - xb, ya - yb)
            total += step
            battery += step * instance.energy_consumption
            if battery > instance.energy_capacity + _TOLERANCE:
                errors.append(
                    f"route {n}: energy {battery:.3f} > {instance.energy_capacity} at {b}"
                )
            if b in chargers:
                battery = 0.0
            elif b in instance.customers:
                served[b] = served.get(b, 0) + 1
            else:
                errors.append(f"route {n}: unknown node {b}")
    missing = [c for c in instance.customers if served.get(c, 0) == 0]
    repeated = [c for c, k in served.items() if k > 1]
    if missing:
        errors.append(f"customers never served: {missing[:10]}")
    if repeated:
        errors.append(f"customers served more than once: {repeated[:10]}")
    return CheckResult(feasible=not errors, cost=total, errors=tuple(errors))
