"""The sequencing engine's input: nodes, demands, arc costs and a load-dependent arc energy.

The engine knows nothing of buildings or drones. Node 0 is the depot, nodes 1..C the customers,
nodes C+1..C+S the charging stations. The energy of an arc is affine in the payload on board,

    energy_wh(i, j, load) = energy_fixed_wh[i, j] + energy_per_kg_wh[i, j] * load,

because eq. 2 (core/energy.py) is linear in the mass carried: this form is exact for the drone
estimate, and the EVRP benchmark is the special case `energy_per_kg_wh = 0`. Keeping the two
matrices (rather than a callback) lets the search evaluate thousands of routes quickly.
The energy since the last charge must never exceed `energy_limit_wh` (eq. 1); it resets at a
station and at the depot.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from core.model import FloatArray


@dataclass(frozen=True, eq=False)
class RoutingProblem:
    """A capacitated routing problem with charging stations and a battery limit.

    `cost` is what the engine minimises (EVRP: distance); `demand[0]` and the stations' demands
    are zero. All matrices are (N, N) with N = 1 + num_customers + num_stations.
    """

    num_customers: int
    cost: FloatArray = field(repr=False)
    energy_fixed_wh: FloatArray = field(repr=False)
    energy_per_kg_wh: FloatArray = field(repr=False)
    demand: FloatArray = field(repr=False)
    capacity: float
    energy_limit_wh: float

    def __post_init__(self) -> None:
        n = self.num_nodes
        if self.num_customers < 0:
            raise ValueError("num_customers must be >= 0")
        for name in ("cost", "energy_fixed_wh", "energy_per_kg_wh"):
            matrix = getattr(self, name)
            if matrix.shape != (n, n):
                raise ValueError(f"{name} must be ({n}, {n}), got {matrix.shape}")
            if not np.all(np.isfinite(matrix)) or np.any(matrix < 0):
                raise ValueError(f"{name} must be finite and >= 0")
        if self.demand.shape != (n,) or np.any(self.demand < 0):
            raise ValueError("demand must be a length-N vector of values >= 0")
        if self.demand[0] != 0 or np.any(self.demand[1 + self.num_customers :] != 0):
            raise ValueError("the depot and the stations have no demand")
        if not (np.isfinite(self.capacity) and self.capacity > 0):
            raise ValueError("capacity must be finite and > 0")
        if not (np.isfinite(self.energy_limit_wh) and self.energy_limit_wh > 0):
            raise ValueError("energy_limit_wh must be finite and > 0")

    @property
    def num_nodes(self) -> int:
        return int(self.cost.shape[0])

    @property
    def customers(self) -> range:
        return range(1, 1 + self.num_customers)

    @property
    def stations(self) -> range:
        return range(1 + self.num_customers, self.num_nodes)

    @cached_property
    def charge_nodes(self) -> np.ndarray:
        """Nodes where the battery is full again: the depot and every station (eq. 1)."""
        return np.array([0, *self.stations], dtype=np.intp)

    def is_charge_node(self, node: int) -> bool:
        return node == 0 or node > self.num_customers

    def arc_energy_wh(self, i: int, j: int, load: float) -> float:
        """Energy of flying arc (i, j) with `load` on board."""
        return float(self.energy_fixed_wh[i, j] + self.energy_per_kg_wh[i, j] * load)
