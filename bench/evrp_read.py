"""Reader for the CEC 2020 EVRP instances (../shared/evrp/README.md), kept out of core/.

Quirks handled: `DIMENSION` counts the depot and the customers only, the stations follow them
in `NODE_COORD_SECTION`; `OPTIMAL_VALUE` is ignored (unreliable); `VEHICLES` is not a limit.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from core.routing.problem import RoutingProblem


@dataclass(frozen=True, eq=False)
class EvrpInstance:
    """One instance as written in its file; ids are the file's 1-based node ids."""

    name: str
    coords: dict[int, tuple[float, float]]
    demand: dict[int, float]
    depot: int
    customers: tuple[int, ...]
    stations: tuple[int, ...]
    capacity: float
    energy_capacity: float
    energy_consumption: float

    def to_problem(self) -> tuple[RoutingProblem, list[int]]:
        """The engine's problem, and the file id of each engine node (0 = depot)."""
        ids = [self.depot, *self.customers, *self.stations]
        xy = np.array([self.coords[i] for i in ids], dtype=float)
        distance = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1))
        demand = np.array([self.demand.get(i, 0.0) if i in self.customers else 0.0 for i in ids])
        problem = RoutingProblem(
            num_customers=len(self.customers),
            cost=distance,
            energy_fixed_wh=distance * self.energy_consumption,
            energy_per_kg_wh=np.zeros_like(distance),
            demand=demand,
            capacity=self.capacity,
            energy_limit_wh=self.energy_capacity,
        )
        return problem, ids


def read_evrp(path: Path) -> EvrpInstance:
    """Parse one `.evrp` file."""
    header: dict[str, str] = {}
    coords: dict[int, tuple[float, float]] = {}
    demand: dict[int, float] = {}
    stations: list[int] = []
    depots: list[int] = []
    section = ""
    for raw in path.read_text().splitlines():
        line = raw.strip()
        if not line or line == "EOF":
            continue
        if line.endswith("SECTION"):
            section = line
            continue
        if ":" in line and section == "":
            key, value = line.split(":", 1)
            header[key.strip()] = value.strip()
            continue
        fields = line.split()
        if section == "NODE_COORD_SECTION":
            coords[int(fields[0])] = (float(fields[1]), float(fields[2]))
        elif section == "DEMAND_SECTION":
            demand[int(fields[0])] = float(fields[1])
        elif section == "STATIONS_COORD_SECTION":
            stations.append(int(fields[0]))
        elif section == "DEPOT_SECTION" and int(fields[0]) != -1:
            depots.append(int(fields[0]))
    depot = depots[0]
    dimension = int(header["DIMENSION"])
    customers = tuple(i for i in range(1, dimension + 1) if i != depot)
    return EvrpInstance(
        name=path.stem,
        coords=coords,
        demand=demand,
        depot=depot,
        customers=customers,
        stations=tuple(stations),
        capacity=float(header["CAPACITY"]),
        energy_capacity=float(header["ENERGY_CAPACITY"]),
        energy_consumption=float(header["ENERGY_CONSUMPTION"]),
    )
