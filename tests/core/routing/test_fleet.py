"""Fleet dispatch with a fake leg planner: every window, release, shift, battery and pad limit
holds on the returned legs, and what cannot be served is reported with its reason."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import pyvrp

from core.airspace.obstacles import ObstacleIndex
from core.energy import path_energy_wh
from core.model import PlanningParams, Vehicle
from core.routing import (
    DispatchDepot,
    DispatchJob,
    DispatchOptions,
    DispatchStation,
    Drone,
    FleetPlan,
    Objective,
    StopKind,
    TimedCustomer,
    UnservedReason,
    fleet,
    plan_fleet,
)
from tests.core.routing.fake_legs import FakeLegPlanner

VEHICLE = Vehicle(battery_wh=60.0, max_payload_kg=3.0)
PARAMS = PlanningParams(cruise_altitude_m=30.0, max_altitude_m=60.0, sample_step_m=2.0)
DEPOT = DispatchDepot("d", 0.0, 0.0, 1000.0)
HOUR = 3600.0
NO_CITY = ObstacleIndex([])
"""The fake leg planner never looks at buildings."""


def _fleet(count: int, shift_end: float = 8 * HOUR, max_trips: int | None = None) -> tuple:
    return tuple(Drone(f"u{k}", VEHICLE, "d", "d", 0.0, shift_end, max_trips) for k in range(count))


def _customers(seed: int, count: int, span: float = 800.0) -> tuple[TimedCustomer, ...]:
    rng = np.random.default_rng(seed)
    out = []
    for k in range(count):
        start = float(rng.uniform(0, 4 * HOUR))
        out.append(
            TimedCustomer(
                f"c{k}",
                *rng.uniform(-span, span, 2),
                float(rng.uniform(0.2, 2.5)),
                time_windows=((start, start + 2 * HOUR),),
                service_s=30.0,
                release_s=float(rng.uniform(0, HOUR)),
            )
        )
    return tuple(out)


def _stations(seed: int, count: int, pads: int = 1) -> tuple[DispatchStation, ...]:
    rng = np.random.default_rng(seed + 100)
    return tuple(
        DispatchStation(f"s{k}", *rng.uniform(-800, 800, 2), charge_power_w=500.0, pads=pads)
        for k in range(count)
    )


def _check(job: DispatchJob, plan: FleetPlan, reserve_wh: float) -> None:
    """Everything from the trips' own legs: payload, energy since charge, windows, releases,
    shifts, and the number of drones charging at each station at any time."""
    parcels = {c.id: c for c in job.customers}
    stations = {s.id: s for s in job.stations}
    served = [
        s.id for d in plan.drones for t in d.trips for s in t.stops if s.kind == StopKind.CUSTOMER
    ]
    assert sorted(served + [u.customer_id for u in plan.unserved]) == sorted(parcels)
    charging: list[tuple[str, float, float]] = []
    for drone_plan, drone in zip(plan.drones, job.drones, strict=True):
        clock = drone.shift_start_s
        for trip in drone_plan.trips:
            ahead = [
                parcels[s.id].payload_kg if s.kind == StopKind.CUSTOMER else 0.0 for s in trip.stops
            ]
            assert sum(ahead) <= drone.vehicle.max_payload_kg + 1e-9
            releases = [parcels[s.id].release_s for s in trip.stops if s.id in parcels]
            assert trip.stops[0].departure_s >= max(releases) - 1e-9
            assert trip.stops[0].arrival_s >= clock - 1e-9
            used = 0.0
            for k, (leg, (a, b)) in enumerate(
                zip(trip.legs, itertools.pairwise(trip.stops), strict=True)
            ):
                energy = path_energy_wh(leg.samples, drone.vehicle, sum(ahead[k + 1 :]))
                used += energy
                assert b.arrival_s == pytest.approx(a.departure_s + leg.duration_s)
                assert b.energy_since_charge_wh == pytest.approx(used)
                assert used <= drone.vehicle.battery_wh - reserve_wh + 1e-6
                if b.kind == StopKind.CUSTOMER:
                    parcel = parcels[b.id]
                    begin = b.departure_s - parcel.service_s
                    assert begin >= b.arrival_s - 1e-9
                    assert not parcel.time_windows or any(
                        w0 - 1e-9 <= begin <= w1 + 1e-9 for w0, w1 in parcel.time_windows
                    )
                elif b.kind == StopKind.STATION:
                    station = stations[b.id]
                    assert b.charge_s == pytest.approx(station.charge_s(used))
                    charging.append((b.id, b.departure_s - b.charge_s, b.departure_s))
                    used = 0.0
                elif b is not trip.stops[-1]:
                    used = 0.0
            clock = trip.stops[-1].arrival_s
        assert clock <= drone.shift_end_s + 1e-6
    for station in job.stations:
        spans = [(a, b) for sid, a, b in charging if sid == station.id]
        for t, _ in spans:
            assert sum(1 for a, b in spans if a <= t < b) <= station.pads


def test_a_fleet_meets_every_window_release_shift_and_battery() -> None:
    job = DispatchJob((DEPOT,), _fleet(4), _customers(1, 40), _stations(1, 5))
    plan = plan_fleet(job, NO_CITY, PARAMS, DispatchOptions(time_budget_s=30), FakeLegPlanner())
    _check(job, plan, 0.15 * VEHICLE.battery_wh)
    assert len(plan.unserved) <= 2
    assert sum(bool(d.trips) for d in plan.drones) >= 2


def test_one_pad_never_charges_two_drones_at_once() -> None:
    # Far customers and a small battery: every trip needs the one station, which has one pad.
    vehicle = Vehicle(battery_wh=30.0, max_payload_kg=3.0)
    drones = tuple(Drone(f"u{k}", vehicle, "d", "d", 0.0, 8 * HOUR) for k in range(3))
    customers = tuple(
        TimedCustomer(f"c{k}", 900.0 + 10 * k, 0.0, 0.5, time_windows=((0.0, 8 * HOUR),))
        for k in range(6)
    )
    stations = (DispatchStation("s", 500.0, 0.0, charge_power_w=100.0, pads=1),)
    job = DispatchJob((DEPOT,), drones, customers, stations)
    options = DispatchOptions(reserve_wh=3.0, time_budget_s=30)
    plan = plan_fleet(job, NO_CITY, PARAMS, options, FakeLegPlanner(detour=0.0))
    _check(job, plan, 3.0)
    assert plan.charging_stops >= 2


def test_reasons_for_what_no_drone_serves() -> None:
    customers = (
        TimedCustomer("heavy", 100.0, 0.0, 4.0),
        TimedCustomer("late", 100.0, 0.0, 1.0, release_s=9 * HOUR),
        TimedCustomer("closed", 100.0, 0.0, 1.0, time_windows=((0.0, 1.0),)),
        TimedCustomer("ok", 100.0, 0.0, 1.0),
    )
    job = DispatchJob((DEPOT,), _fleet(1), customers)
    plan = plan_fleet(job, NO_CITY, PARAMS, DispatchOptions(time_budget_s=20), FakeLegPlanner())
    reasons = {u.customer_id: u.reason for u in plan.unserved}
    assert reasons == {
        "heavy": UnservedReason.PAYLOAD_TOO_HEAVY,
        "late": UnservedReason.RELEASE_AFTER_SHIFT,
        "closed": UnservedReason.TIME_WINDOW,
    }


def test_a_window_the_real_legs_miss_is_unserved_not_late() -> None:
    # The estimate makes the window (about 90 s there, with the time to recharge what it
    # flew), the real leg's wide detour does not (about 130 s).
    customers = (TimedCustomer("c", 600.0, 0.0, 1.0, time_windows=((0.0, 100.0),)),)
    big = Vehicle(battery_wh=500.0, max_payload_kg=3.0)
    job = DispatchJob((DEPOT,), (Drone("u", big, "d", "d"),), customers)
    plan = plan_fleet(
        job, NO_CITY, PARAMS, DispatchOptions(time_budget_s=20), FakeLegPlanner(detour=3.0)
    )
    assert [(u.customer_id, u.reason) for u in plan.unserved] == [("c", UnservedReason.TIME_WINDOW)]


def test_max_trips_and_the_shift_bound_the_day() -> None:
    job = DispatchJob((DEPOT,), _fleet(1, shift_end=8 * HOUR, max_trips=2), _customers(3, 12))
    plan = plan_fleet(job, NO_CITY, PARAMS, DispatchOptions(time_budget_s=20), FakeLegPlanner())
    assert len(plan.drones[0].trips) <= 2
    _check(job, plan, 0.15 * VEHICLE.battery_wh)
    assert {u.reason for u in plan.unserved} <= {
        UnservedReason.NO_VEHICLE_FITS,
        UnservedReason.TIME_WINDOW,
    }
    assert plan.unserved


@pytest.mark.parametrize("objective", list(Objective))
def test_every_objective_gives_a_checked_plan(objective: Objective) -> None:
    job = DispatchJob((DEPOT,), _fleet(3), _customers(5, 15), _stations(5, 3))
    options = DispatchOptions(objective=objective, time_budget_s=20)
    plan = plan_fleet(job, NO_CITY, PARAMS, options, FakeLegPlanner())
    _check(job, plan, 0.15 * VEHICLE.battery_wh)
    if objective == Objective.VEHICLES:
        assert sum(bool(d.trips) for d in plan.drones) == 1


def test_separate_start_and_end_depots() -> None:
    other = DispatchDepot("e", 400.0, 400.0, 1000.0)
    drones = (Drone("u", VEHICLE, "d", "e", 0.0, 8 * HOUR),)
    job = DispatchJob((DEPOT, other), drones, _customers(7, 6, span=400.0))
    plan = plan_fleet(job, NO_CITY, PARAMS, DispatchOptions(time_budget_s=20), FakeLegPlanner())
    trips = plan.drones[0].trips
    assert trips[0].stops[0].id == "d" and trips[-1].stops[-1].id == "e"
    assert all(t.stops[-1].id == "d" for t in trips[:-1])
    _check(job, plan, 0.15 * VEHICLE.battery_wh)


def test_parcels_the_search_leaves_out_get_a_second_chance_on_real_legs(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # A search that serves nothing: every parcel must then find a trip of its own in a day
    # that still holds on real legs, windows and pads included.
    def nothing(data: pyvrp.ProblemData, *_: object) -> pyvrp.Solution:
        return pyvrp.Solution(data, [])

    monkeypatch.setattr(fleet, "search_vrp", nothing)
    job = DispatchJob((DEPOT,), _fleet(2), _customers(11, 6, span=400.0), _stations(11, 2))
    plan = plan_fleet(job, NO_CITY, PARAMS, DispatchOptions(time_budget_s=20), FakeLegPlanner())
    _check(job, plan, 0.15 * VEHICLE.battery_wh)
    assert not plan.unserved
    assert all(
        sum(s.kind == StopKind.CUSTOMER for s in t.stops) == 1 for d in plan.drones for t in d.trips
    )


def test_a_parcel_with_two_windows_is_handed_over_in_one_of_them() -> None:
    # The first window closes before any drone gets there: the second one serves.
    customers = tuple(
        TimedCustomer(
            f"c{k}",
            300.0 + 50 * k,
            200.0,
            1.0,
            time_windows=((0.0, 5.0), (2 * HOUR + 600 * k, 3 * HOUR + 600 * k)),
            service_s=60.0,
        )
        for k in range(3)
    )
    job = DispatchJob((DEPOT,), _fleet(2), customers)
    plan = plan_fleet(job, NO_CITY, PARAMS, DispatchOptions(time_budget_s=20), FakeLegPlanner())
    _check(job, plan, 0.15 * VEHICLE.battery_wh)
    assert not plan.unserved
    handed = [
        s.departure_s - 60.0
        for d in plan.drones
        for t in d.trips
        for s in t.stops
        if s.kind == StopKind.CUSTOMER
    ]
    assert all(begin >= 2 * HOUR for begin in handed)


def test_a_window_shorter_than_a_second_is_judged_on_the_clock() -> None:
    customers = (TimedCustomer("c", 300.0, 0.0, 1.0, time_windows=((25.2, 25.7),)),)
    job = DispatchJob((DEPOT,), _fleet(1), customers)
    plan = plan_fleet(job, NO_CITY, PARAMS, DispatchOptions(time_budget_s=20), FakeLegPlanner())
    # The search's whole seconds cannot hold it; the real legs (about 25 s there) can.
    assert not plan.unserved
    _check(job, plan, 0.15 * VEHICLE.battery_wh)


def test_when_not_all_fit_the_higher_priority_is_served() -> None:
    # One trip of 3 kg: one of the two 2 kg parcels, the one of higher priority.
    customers = (
        TimedCustomer("low", 200.0, 100.0, 2.0, priority=0),
        TimedCustomer("high", 200.0, -100.0, 2.0, priority=5),
    )
    job = DispatchJob((DEPOT,), _fleet(1, max_trips=1), customers)
    plan = plan_fleet(job, NO_CITY, PARAMS, DispatchOptions(time_budget_s=20), FakeLegPlanner())
    assert [(u.customer_id, u.reason) for u in plan.unserved] == [
        ("low", UnservedReason.NO_VEHICLE_FITS)
    ]


def test_reach_is_decided_on_real_legs_not_on_the_estimate() -> None:
    # 1650 m out and back: about 54 Wh on the 1.1 x estimate, 48.5 Wh on the straight real
    # legs, against 51 Wh usable: served, as the single-drone layer would.
    customers = (TimedCustomer("far", 1650.0, 0.0, 1.0),)
    job = DispatchJob((DEPOT,), _fleet(1), customers)
    plan = plan_fleet(
        job, NO_CITY, PARAMS, DispatchOptions(time_budget_s=20), FakeLegPlanner(detour=0.0)
    )
    assert not plan.unserved
    _check(job, plan, 0.15 * VEHICLE.battery_wh)
