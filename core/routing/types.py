"""Public types of the drone delivery planner; the HTTP service maps them to JSON.

All are frozen dataclasses that validate themselves, so a plan handed out is well formed.
Coordinates are local metres (x east, y north); stops are on the ground.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from core.model import LegResult
from core.routing.engine import DEFAULT_METHOD, METHODS
from core.routing.solution import UnservedReason

__all__ = [
    "ChargingStation",
    "Customer",
    "DeliveryJob",
    "DeliveryPlan",
    "RoutingOptions",
    "Stop",
    "StopKind",
    "Trip",
    "Unserved",
    "UnservedReason",
]


class StopKind(enum.StrEnum):
    """What a stop of a trip is."""

    DEPOT = "depot"
    CUSTOMER = "customer"
    STATION = "station"


def _require(condition: bool, message: str) -> None:
    if not condition:
        raise ValueError(message)


def _finite(**values: float) -> None:
    for name, value in values.items():
        _require(math.isfinite(value), f"{name} must be finite, got {value!r}")


@dataclass(frozen=True)
class Customer:
    """A delivery: where, and the parcel's mass."""

    id: str
    x_m: float
    y_m: float
    payload_kg: float

    def __post_init__(self) -> None:
        _require(bool(self.id), "customer id must not be empty")
        _finite(x_m=self.x_m, y_m=self.y_m, payload_kg=self.payload_kg)
        _require(self.payload_kg >= 0, f"customer {self.id!r}: payload_kg must be >= 0")


@dataclass(frozen=True)
class ChargingStation:
    """A place on the ground where the battery is full again."""

    id: str
    x_m: float
    y_m: float

    def __post_init__(self) -> None:
        _require(bool(self.id), "station id must not be empty")
        _finite(x_m=self.x_m, y_m=self.y_m)


@dataclass(frozen=True)
class DeliveryJob:
    """A depot, the customers to serve and the charging stations that may be used."""

    depot_x_m: float
    depot_y_m: float
    customers: tuple[Customer, ...]
    stations: tuple[ChargingStation, ...] = ()

    def __post_init__(self) -> None:
        _finite(depot_x_m=self.depot_x_m, depot_y_m=self.depot_y_m)
        ids = [c.id for c in self.customers]
        _require(len(set(ids)) == len(ids), "customer ids must be unique")
        station_ids = [s.id for s in self.stations]
        _require(len(set(station_ids)) == len(station_ids), "station ids must be unique")


@dataclass(frozen=True)
class RoutingOptions:
    """How to sequence: the method, the battery reserve kept back, the wall-clock budget of
    the whole call and the seed of every random choice."""

    method: str = DEFAULT_METHOD
    reserve_wh: float = 0.0
    time_budget_s: float = 5.0
    seed: int = 0

    def __post_init__(self) -> None:
        _require(self.method in METHODS, f"method must be one of {METHODS}")
        _finite(reserve_wh=self.reserve_wh, time_budget_s=self.time_budget_s)
        _require(self.reserve_wh >= 0, "reserve_wh must be >= 0")
        _require(self.time_budget_s > 0, "time_budget_s must be > 0")


@dataclass(frozen=True)
class Stop:
    """A stop of a trip, with the state on arrival: time since the trip left the depot,
    energy used since the last charge (eq. 1) and the payload still on board."""

    kind: StopKind
    id: str
    x_m: float
    y_m: float
    arrival_s: float
    energy_since_charge_wh: float
    payload_on_board_kg: float

    def __post_init__(self) -> None:
        _require(self.kind in tuple(StopKind), f"kind must be one of {tuple(StopKind)}")
        _finite(
            x_m=self.x_m,
            y_m=self.y_m,
            arrival_s=self.arrival_s,
            energy_since_charge_wh=self.energy_since_charge_wh,
            payload_on_board_kg=self.payload_on_board_kg,
        )
        _require(self.arrival_s >= 0, "arrival_s must be >= 0")
        _require(self.energy_since_charge_wh >= 0, "energy_since_charge_wh must be >= 0")
        _require(self.payload_on_board_kg >= 0, "payload_on_board_kg must be >= 0")


@dataclass(frozen=True)
class Trip:
    """One flight from the depot back to it; `legs[k]` flies from `stops[k]` to `stops[k+1]`."""

    stops: tuple[Stop, ...]
    legs: tuple[LegResult, ...]

    def __post_init__(self) -> None:
        _require(len(self.stops) >= 2, "a trip has at least two stops")
        _require(
            self.stops[0].kind == StopKind.DEPOT and self.stops[-1].kind == StopKind.DEPOT,
            "a trip starts and ends at the depot",
        )
        _require(
            all(s.kind != StopKind.DEPOT for s in self.stops[1:-1]),
            "a trip passes the depot only at its ends",
        )
        _require(len(self.legs) == len(self.stops) - 1, "one leg between consecutive stops")

    def leg_payload_kg(self, k: int) -> float:
        """Payload on board while `legs[k]` is flown: the parcel of `stops[k]` has been
        delivered, so it is what arrives at `stops[k + 1]`."""
        return self.stops[k + 1].payload_on_board_kg


@dataclass(frozen=True)
class Unserved:
    """A customer left out, with a stable snake_case reason and a readable message."""

    customer_id: str
    reason: UnservedReason
    message: str

    def __post_init__(self) -> None:
        _require(
            self.reason in tuple(UnservedReason), f"reason must be one of {tuple(UnservedReason)}"
        )


@dataclass(frozen=True)
class DeliveryPlan:
    """Verified trips, the customers not served, and totals over every leg."""

    trips: tuple[Trip, ...]
    unserved: tuple[Unserved, ...]
    total_energy_wh: float
    total_distance_m: float
    total_duration_s: float
    charging_stops: int

    def __post_init__(self) -> None:
        _finite(
            total_energy_wh=self.total_energy_wh,
            total_distance_m=self.total_distance_m,
            total_duration_s=self.total_duration_s,
        )
        _require(
            min(self.total_energy_wh, self.total_distance_m, self.total_duration_s) >= 0,
            "totals must be >= 0",
        )
        _require(self.charging_stops >= 0, "charging_stops must be >= 0")
