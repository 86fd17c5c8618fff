"""Reader and independent checker for the MTVRPTWR instances (../shared/mtvrptwr/README.md).

Kept apart from PyVRP on purpose: the benchmark loads the instances with `pyvrp.read`, and this
module re-reads the same files with its own parser so that a solution's feasibility and cost are
judged by code that shares nothing with the solver. It follows the README's conventions: node 1
of the `.vrp` file is the depot, customer `k` of a `.sol` route is node `k + 1` (PyVRP location
`k`), `0` in a route is a return to the depot to reload, and distances are DIMACS-rounded
(Euclidean distance truncated to one decimal, times 10). Times, windows, release times, demands
and capacities are scaled by 10 and truncated the same way, as `pyvrp.read(...,
round_func="dimacs")` does, so a travel of DIMACS length `d` takes `d` time units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

_SCALE = 10


def _dimacs(value: float) -> int:
    """`value` times 10, truncated: the DIMACS convention for every number of the instance."""
    return int(_SCALE * value)


@dataclass(frozen=True, eq=False)
class Instance:
    """One instance with DIMACS-scaled integers; index 0 is the depot, 1..n the customers."""

    name: str
    coords: tuple[tuple[float, float], ...]
    demand: tuple[int, ...]
    early: tuple[int, ...]
    late: tuple[int, ...]
    release: tuple[int, ...]
    service: int
    capacity: int
    vehicles: int

    @property
    def num_customers(self) -> int:
        """Customers of the instance (the depot excluded)."""
        return len(self.coords) - 1

    def distance(self, a: int, b: int) -> int:
        """DIMACS distance (and travel time) between nodes `a` and `b`."""
        (xa, ya), (xb, yb) = self.coords[a], self.coords[b]
        return _dimacs(math.sqrt((xa - xb) ** 2 + (ya - yb) ** 2))


@dataclass(frozen=True)
class KnownSolution:
    """The `.sol` file: per vehicle its trips (customer numbers), the cost, proven or not."""

    vehicles: tuple[tuple[tuple[int, ...], ...], ...]
    cost: int
    optimal: bool


@dataclass(frozen=True)
class Check:
    """Verdict of `check_solution`: feasible when `errors` is empty; `cost` in DIMACS units."""

    cost: int
    errors: tuple[str, ...] = field(default=())

    @property
    def feasible(self) -> bool:
        """No constraint of the instance is violated."""
        return not self.errors


def _sections(path: Path) -> tuple[dict[str, str], dict[str, list[list[str]]]]:
    """Header `KEY: value` pairs and the rows of each `*_SECTION`."""
    header: dict[str, str] = {}
    sections: dict[str, list[list[str]]] = {}
    current: list[list[str]] | None = None
    for raw in path.read_text().splitlines():
        line = raw.strip()
        if not line or line == "EOF":
            continue
        if line.endswith("_SECTION"):
            current = sections.setdefault(line, [])
        elif ":" in line and current is None:
            key, value = line.split(":", 1)
            header[key.strip()] = value.strip()
        elif current is not None:
            current.append(line.split())
    return header, sections


def _column(rows: list[list[str]], size: int, col: int = 1) -> list[float]:
    """Column `col` of a node-indexed section as a list by 0-based node index."""
    values = [0.0] * size
    for row in rows:
        values[int(row[0]) - 1] = float(row[col])
    return values


def read_instance(path: Path) -> Instance:
    """Parse one `.vrp` file of the collection (single depot at node 1)."""
    header, sections = _sections(path)
    size = int(header["DIMENSION"])
    if [row[0] for row in sections.get("DEPOT_SECTION", [["1"]]) if row[0] != "-1"] != ["1"]:
        raise ValueError(f"{path.name}: only a single depot at node 1 is supported")
    xs = _column(sections["NODE_COORD_SECTION"], size, 1)
    ys = _column(sections["NODE_COORD_SECTION"], size, 2)
    windows = sections["TIME_WINDOW_SECTION"]
    return Instance(
        name=header.get("NAME", path.stem),
        coords=tuple(zip(xs, ys, strict=True)),
        demand=tuple(_dimacs(v) for v in _column(sections["DEMAND_SECTION"], size)),
        early=tuple(_dimacs(v) for v in _column(windows, size, 1)),
        late=tuple(_dimacs(v) for v in _column(windows, size, 2)),
        release=tuple(_dimacs(v) for v in _column(sections["RELEASE_TIME_SECTION"], size)),
        service=_dimacs(float(header.get("SERVICE_TIME", "0"))),
        capacity=_dimacs(float(header["CAPACITY"])),
        vehicles=int(header["VEHICLES"]),
    )


def read_known_solution(path: Path) -> KnownSolution:
    """Parse one `.sol` file: `Route #k:` lines, `Cost:` and `Optimal:`."""
    vehicles: list[tuple[tuple[int, ...], ...]] = []
    cost: int | None = None
    optimal = False
    for raw in path.read_text().splitlines():
        key, _, value = raw.partition(":")
        if key.startswith("Route"):
            vehicles.append(split_trips([int(v) for v in value.split()]))
        elif key.strip() == "Cost":
            cost = int(float(value))
        elif key.strip() == "Optimal":
            optimal = value.strip() == "True"
    if cost is None:
        raise ValueError(f"{path.name}: no Cost line")
    return KnownSolution(tuple(vehicles), cost, optimal)


def split_trips(visits: list[int]) -> tuple[tuple[int, ...], ...]:
    """A vehicle's visit list with `0` = reload split into its non-empty trips."""
    trips: list[tuple[int, ...]] = []
    current: list[int] = []
    for visit in [*visits, 0]:
        if visit == 0:
            if current:
                trips.append(tuple(current))
            current = []
        else:
            current.append(visit)
    return tuple(trips)


def check_solution(instance: Instance, vehicles: tuple[tuple[tuple[int, ...], ...], ...]) -> Check:
    """Cost and violations of a solution given as trips per vehicle, from the instance alone.

    Each vehicle leaves the depot at time 0; a trip leaves once the vehicle is back and every
    parcel of the trip is released; service starts at the window's opening at the earliest and
    no later than its close; every trip's load fits the capacity; every return to the depot is
    within the depot's window; every customer is served exactly once by at most `vehicles`.
    """
    errors: list[str] = []
    cost = 0
    served: list[int] = []
    if len(vehicles) > instance.vehicles:
        errors.append(f"{len(vehicles)} vehicles used, {instance.vehicles} available")
    for k, trips in enumerate(vehicles):
        clock = instance.early[0]
        for t, trip in enumerate(trips):
            where = f"vehicle {k} trip {t}"
            if not all(0 < c <= instance.num_customers for c in trip):
                errors.append(f"{where}: unknown customer in {trip}")
                continue
            served.extend(trip)
            if sum(instance.demand[c] for c in trip) > instance.capacity:
                errors.append(f"{where}: load over capacity")
            clock = max(clock, *(instance.release[c] for c in trip))
            here = 0
            for c in trip:
                cost += instance.distance(here, c)
                clock = max(clock + instance.distance(here, c), instance.early[c])
                if clock > instance.late[c]:
                    errors.append(f"{where}: customer {c} served at {clock} > {instance.late[c]}")
                clock += instance.service
                here = c
            cost += instance.distance(here, 0)
            clock += instance.distance(here, 0)
            if clock > instance.late[0]:
                errors.append(f"{where}: back at the depot at {clock} > {instance.late[0]}")
    missing = set(range(1, instance.num_customers + 1)) - set(served)
    if missing:
        errors.append(f"{len(missing)} customers not served")
    if len(served) != len(set(served)):
        errors.append("a customer is served more than once")
    return Check(cost, tuple(errors))
