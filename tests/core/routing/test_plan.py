"""The drone layer with a fake leg planner: verified trips, repairs, reasons, cached legs."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core.energy import path_energy_wh
from core.model import PlanningParams, Vehicle
from core.routing import (
    ChargingStation,
    Customer,
    DeliveryJob,
    DeliveryPlan,
    RoutingOptions,
    plan_deliveries,
)
from tests.core.routing.fake_legs import FakeLegPlanner

VEHICLE = Vehicle(battery_wh=60.0, max_payload_kg=5.0)
PARAMS = PlanningParams(cruise_altitude_m=30.0, max_altitude_m=60.0, sample_step_m=2.0)


def _job(seed: int, customers: int, stations: int, span: float = 1500.0) -> DeliveryJob:
    rng = np.random.default_rng(seed)
    return DeliveryJob(
        depot_x_m=0.0,
        depot_y_m=0.0,
        customers=tuple(
            Customer(f"c{i}", *rng.uniform(-span, span, 2), float(rng.uniform(0.2, 6.0)))
            for i in range(customers)
        ),
        stations=tuple(
            ChargingStation(f"s{i}", *rng.uniform(-span, span, 2)) for i in range(stations)
        ),
    )


def _verify(job: DeliveryJob, plan: DeliveryPlan, vehicle: Vehicle, limit: float) -> None:
    """Recompute everything from the legs' own samples: each leg flies the parcels of the
    customers still ahead (none left on the way home: exactly 0 kg), its energy is that of
    its samples with that load, and the energy since the last charge keeps the limit."""
    payloads = {c.id: c.payload_kg for c in job.customers}
    served = [s.id for t in plan.trips for s in t.stops if s.kind == "customer"]
    unserved = [u.customer_id for u in plan.unserved]
    assert sorted(served + unserved) == sorted(payloads)
    for trip in plan.trips:
        ahead = [payloads[s.id] if s.kind == "customer" else 0.0 for s in trip.stops]
        assert trip.stops[0].payload_on_board_kg <= vehicle.max_payload_kg + 1e-9
        used = 0.0
        for k, (leg, a, b) in enumerate(zip(trip.legs, trip.stops, trip.stops[1:], strict=False)):
            assert np.allclose(leg.samples[0], [a.x_m, a.y_m, 0.0])
            assert np.allclose(leg.samples[-1], [b.x_m, b.y_m, 0.0])
            load = math.fsum(ahead[k + 1 :])
            assert trip.leg_payload_kg(k) == pytest.approx(load, abs=1e-12)
            assert leg.energy_wh == pytest.approx(
                path_energy_wh(leg.samples, vehicle, trip.leg_payload_kg(k)), rel=1e-12
            )
            used += leg.energy_wh
            assert used <= limit + 1e-6
            assert abs(b.energy_since_charge_wh - used) < 1e-6
            if b.kind != "customer":
                used = 0.0
        assert trip.stops[-1].payload_on_board_kg == 0.0


@settings(max_examples=10, deadline=None, derandomize=True)
@given(
    seed=st.integers(0, 10_000),
    customers=st.integers(0, 8),
    stations=st.integers(0, 3),
    method=st.sampled_from(["hybrid", "savings"]),
    reserve=st.sampled_from([0.0, 10.0]),
)
def test_plans_are_verified_on_real_legs(
    seed: int, customers: int, stations: int, method: str, reserve: float
) -> None:
    job = _job(seed, customers, stations)
    options = RoutingOptions(method=method, reserve_wh=reserve, time_budget_s=3.0, seed=seed)
    plan = plan_deliveries(job, None, VEHICLE, PARAMS, options, leg_planner=FakeLegPlanner())
    _verify(job, plan, VEHICLE, VEHICLE.battery_wh - reserve)


def test_costly_real_legs_get_repaired() -> None:
    job = _job(4, 10, 4, span=1200.0)
    fake = FakeLegPlanner(detour=0.9)
    plan = plan_deliveries(
        job, None, VEHICLE, PARAMS, RoutingOptions(time_budget_s=5.0), leg_planner=fake
    )
    _verify(job, plan, VEHICLE, VEHICLE.battery_wh)
    keys = [(s, g, round(p, 9)) for s, g, p in fake.calls]
    assert len(keys) == len(set(keys)), "a leg was planned twice"


def test_reasons_for_unserved_customers() -> None:
    job = DeliveryJob(
        0.0,
        0.0,
        customers=(
            Customer("ok", 300.0, 0.0, 1.0),
            Customer("heavy", 200.0, 0.0, 9.0),
            Customer("far", 50_000.0, 0.0, 1.0),
            Customer("zone", 0.0, 300.0, 1.0),
            Customer("walled", 0.0, -300.0, 1.0),
        ),
        stations=(ChargingStation("s", -300.0, 0.0),),
    )
    fake = FakeLegPlanner(zones=((0.0, 300.0, 20.0),), walled=((0.0, -300.0, 20.0),))
    plan = plan_deliveries(
        job, None, VEHICLE, PARAMS, RoutingOptions(time_budget_s=3.0), leg_planner=fake
    )
    reasons = {u.customer_id: u.reason for u in plan.unserved}
    assert reasons == {
        "heavy": "payload_too_heavy",
        "far": "unreachable",
        "zone": "in_safety_zone",
        "walled": "no_leg",
    }
    assert [s.id for t in plan.trips for s in t.stops if s.kind == "customer"] == ["ok"]
    _verify(job, plan, VEHICLE, VEHICLE.battery_wh)


def test_budget_too_small_raises() -> None:
    import pytest

    from core.model import PlanningTimeoutError

    class SlowPlanner(FakeLegPlanner):
        def __call__(self, *args, **kwargs):  # type: ignore[no-untyped-def]
            import time

            time.sleep(0.05)
            return super().__call__(*args, **kwargs)

    job = _job(2, 12, 2)
    with pytest.raises(PlanningTimeoutError):
        plan_deliveries(
            job,
            None,
            VEHICLE,
            PARAMS,
            RoutingOptions(method="savings", time_budget_s=0.2),
            leg_planner=SlowPlanner(),
        )
