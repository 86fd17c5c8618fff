"""plan_deliveries with the real leg planner on a small drawn city.

y
300  .  c2  .   .
150  . [B1]  . c3 [B2]
  0  D   .  c1  .   s1
     0  100 200 300 400  x
"""

from __future__ import annotations

from shapely.geometry import box

from core.airspace.obstacles import ObstacleIndex
from core.energy import path_energy_wh
from core.model import Building, PlanningParams, Vehicle
from core.routing import ChargingStation, Customer, DeliveryJob, RoutingOptions, plan_deliveries


def test_small_city_plan_is_verified() -> None:
    buildings = [
        Building(box(80, 120, 140, 180), 40.0, "B1"),
        Building(box(380, 120, 440, 180), 120.0, "B2"),
    ]
    index = ObstacleIndex(buildings)
    vehicle = Vehicle(battery_wh=20.0, max_payload_kg=3.0)
    params = PlanningParams(cruise_altitude_m=60.0, max_altitude_m=90.0, time_budget_s=2.0)
    job = DeliveryJob(
        0.0,
        0.0,
        customers=(
            Customer("c1", 200.0, 0.0, 1.0),
            Customer("c2", 100.0, 300.0, 1.5),
            Customer("c3", 300.0, 150.0, 1.0),
            Customer("inside", 110.0, 150.0, 0.5),
        ),
        stations=(ChargingStation("s1", 400.0, 0.0),),
    )
    plan = plan_deliveries(job, index, vehicle, params, RoutingOptions(time_budget_s=20.0))
    assert [(u.customer_id, u.reason) for u in plan.unserved] == [("inside", "in_safety_zone")]
    served = sorted(s.id for t in plan.trips for s in t.stops if s.kind == "customer")
    assert served == ["c1", "c2", "c3"]
    payloads = {c.id: c.payload_kg for c in job.customers}
    for trip in plan.trips:
        load = sum(payloads[s.id] for s in trip.stops if s.kind == "customer")
        used = 0.0
        for leg, stop in zip(trip.legs, trip.stops[1:], strict=True):
            used += path_energy_wh(leg.samples, vehicle, load)
            assert used <= vehicle.battery_wh + 1e-6
            assert leg.report.min_clearance_m >= params.safety_distance_m - 1e-6
            if stop.kind == "customer":
                load -= payloads[stop.id]
            else:
                used = 0.0
