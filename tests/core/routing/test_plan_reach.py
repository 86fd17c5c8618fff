"""A customer is `unreachable` only when the real legs say so, never on the 1.1 x estimate.

    y
  250  .   .   c
    0  D . . .  s
       0       600 x     battery 12 Wh: D -> s 11.67, s -> c 6.23 + c -> s 5.19, s -> D 9.73

Every route that serves c is D -> s -> c -> s -> D; its estimate (1.1 x the straight legs the
fake planner flies) breaks 12 Wh on every leg but the last, its real legs keep it.
"""

from __future__ import annotations

import itertools

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from core.model import LegResult, PlanningParams, Vehicle
from core.routing import (
    ChargingStation,
    Customer,
    DeliveryJob,
    RoutingOptions,
    RoutingProblem,
    UnservedReason,
    plan_deliveries,
)
from core.routing.charging import insert_stations
from tests.core.routing.fake_legs import FakeLegPlanner

PARAMS = PlanningParams(cruise_altitude_m=30.0, max_altitude_m=60.0, sample_step_m=2.0)
JOB = DeliveryJob(
    0.0, 0.0, (Customer("c", 600.0, 250.0, 2.0),), (ChargingStation("s", 600.0, 0.0),)
)


def _plan(job: DeliveryJob, vehicle: Vehicle, planner: FakeLegPlanner):  # type: ignore[no-untyped-def]
    return plan_deliveries(
        job, None, vehicle, PARAMS, RoutingOptions(time_budget_s=5.0), leg_planner=planner
    )


def test_served_when_the_real_legs_fit_the_battery() -> None:
    planner = FakeLegPlanner(detour=0.0)
    plan = _plan(JOB, Vehicle(battery_wh=12.0), planner)
    assert plan.unserved == ()
    assert [[s.id for s in t.stops] for t in plan.trips] == [["depot", "s", "c", "s", "depot"]]
    assert max(t.stops[2].energy_since_charge_wh for t in plan.trips) <= 12.0


def test_unreachable_when_the_real_legs_break_the_battery() -> None:
    """s -> c -> s needs 11.415 Wh on the real legs: with 11.4 Wh nothing serves c, and the
    answer comes from legs actually flown."""
    planner = FakeLegPlanner(detour=0.0)
    plan = _plan(JOB, Vehicle(battery_wh=11.4), planner)
    assert [(u.customer_id, u.reason) for u in plan.unserved] == [("c", UnservedReason.UNREACHABLE)]
    assert plan.trips == ()
    assert planner.calls, "declared unreachable without flying a leg"


def _real_problem(job: DeliveryJob, vehicle: Vehicle, planner: FakeLegPlanner) -> RoutingProblem:
    """The job with every arc at the energy of its real (fake) leg."""
    xy = [(job.depot_x_m, job.depot_y_m)]
    xy += [(c.x_m, c.y_m) for c in job.customers] + [(s.x_m, s.y_m) for s in job.stations]
    n = len(xy)
    fixed, per_kg = np.zeros((n, n)), np.zeros((n, n))
    for i, j in itertools.permutations(range(n), 2):
        leg = planner((*xy[i], 0.0), (*xy[j], 0.0), None, vehicle, PARAMS, 0.0)
        assert isinstance(leg, LegResult)
        fixed[i, j] = leg.energy_wh
        per_kg[i, j] = leg.energy_wh / vehicle.mass_kg(0.0)
    demand = np.zeros(n)
    demand[1 : 1 + len(job.customers)] = [c.payload_kg for c in job.customers]
    return RoutingProblem(
        num_customers=len(job.customers),
        cost=fixed,
        energy_fixed_wh=fixed,
        energy_per_kg_wh=per_kg,
        demand=demand,
        capacity=vehicle.max_payload_kg,
        energy_limit_wh=vehicle.battery_wh,
    )


@settings(max_examples=15, deadline=None, derandomize=True)
@given(
    seed=st.integers(0, 10_000),
    customers=st.integers(1, 6),
    stations=st.integers(0, 3),
    battery_wh=st.floats(8.0, 30.0),
)
def test_unreachable_means_no_real_route_alone(
    seed: int, customers: int, stations: int, battery_wh: float
) -> None:
    """Against brute force: with every real leg known, a customer is unreachable exactly
    when no station insertion serves it on its own."""
    rng = np.random.default_rng(seed)
    job = DeliveryJob(
        0.0,
        0.0,
        tuple(
            Customer(f"c{i}", *rng.uniform(-900, 900, 2), float(rng.uniform(0.1, 3.0)))
            for i in range(customers)
        ),
        tuple(ChargingStation(f"s{i}", *rng.uniform(-900, 900, 2)) for i in range(stations)),
    )
    vehicle = Vehicle(battery_wh=battery_wh)
    planner = FakeLegPlanner(detour=0.0)
    plan = _plan(job, vehicle, planner)
    real = _real_problem(job, vehicle, FakeLegPlanner(detour=0.0))
    unreachable = {u.customer_id for u in plan.unserved if u.reason == UnservedReason.UNREACHABLE}
    for node, customer in enumerate(job.customers, start=1):
        alone = insert_stations(real, [node])
        assert (customer.id in unreachable) == (alone is None), customer.id
