"""Trip re-assignment for multi-trip solutions: the same trips, given to the vehicles anew.

With reloads, a distance objective depends only on the trips, not on which vehicle flies which
trip in which order; but the local search sees the vehicles' schedules. A trip squeezed between
two others on a busy vehicle cannot take one more client without pushing every later trip past
its windows, although another vehicle has room for it. `reassign_trips` deals the trips of a
solution to the vehicles again (randomised list scheduling, earliest release first), so a new
side run of the search starts from a solution of the same cost whose slack lies elsewhere.
"""

from __future__ import annotations

import random
from collections.abc import Sequence

import pyvrp
from pyvrp import Activity, ActivityType

# Random jitter of the earliest start used to order the trips, as a share of the shift.
_ORDER_JITTER = 0.2

Trip = tuple[int, ...]  # client indices in visiting order


def _trips(solution: pyvrp.Solution) -> list[Trip]:
    """Every non-empty trip of the solution."""
    trips: list[Trip] = []
    for route in solution.routes():
        current: list[int] = []
        for activity in route.schedule():
            if activity.is_client():
                current.append(activity.idx)
            elif current:
                trips.append(tuple(current))
                current = []
    return trips


def _single_depot_type(data: pyvrp.ProblemData) -> pyvrp.VehicleType | None:
    """The vehicle type when the fleet is interchangeable: one type, one depot to reload at."""
    if data.num_vehicle_types != 1 or data.num_shipments:
        return None
    vehicle = data.vehicle_type(0)
    depot = vehicle.start_depot
    if vehicle.end_depot != depot or list(vehicle.reload_depots) != [depot]:
        return None
    return vehicle if vehicle.num_available >= 2 else None


def _trip_end(
    data: pyvrp.ProblemData, vehicle: pyvrp.VehicleType, trip: Trip, start: int
) -> int | None:
    """Back-at-the-depot time of `trip` leaving at `start`; None if a window is missed."""
    duration = data.duration_matrix(vehicle.profile)
    depot = data.depot(vehicle.start_depot)
    clock, here = start, depot.location
    for index in trip:
        client = data.client(index)
        clock = max(clock + int(duration[here, client.location]), client.tw_early)
        if clock > client.tw_late:
            return None
        clock += client.service_duration
        here = client.location
    return clock + int(duration[here, depot.location]) + depot.service_duration


def _deal(
    data: pyvrp.ProblemData, vehicle: pyvrp.VehicleType, trips: Sequence[Trip], rng: random.Random
) -> list[list[Trip]] | None:
    """Trips per vehicle, or None when a trip fits on no vehicle in time."""
    release = {t: max([vehicle.tw_early, *(data.client(c).release_time for c in t)]) for t in trips}
    jitter = _ORDER_JITTER * (vehicle.tw_late - vehicle.tw_early)
    order = sorted(trips, key=lambda t: release[t] + rng.random() * jitter)
    free_at = [vehicle.tw_early] * vehicle.num_available
    dealt: list[list[Trip]] = [[] for _ in free_at]
    for trip in order:
        vehicles = list(range(len(free_at)))
        rng.shuffle(vehicles)
        for k in vehicles:
            end = _trip_end(data, vehicle, trip, max(free_at[k], release[trip]))
            if end is not None and end <= vehicle.tw_late:
                free_at[k] = end
                dealt[k].append(trip)
                break
        else:
            return None
    return dealt


def _solution(
    data: pyvrp.ProblemData, vehicle: pyvrp.VehicleType, dealt: list[list[Trip]]
) -> pyvrp.Solution:
    """The PyVRP solution flying `dealt`, reloading at the depot between trips."""
    reload = Activity(ActivityType.DEPOT, vehicle.start_depot)
    routes = []
    for trips in dealt:
        if not trips:
            continue
        activities: list[Activity] = []
        for n, trip in enumerate(trips):
            if n:
                activities.append(reload)
            activities.extend(Activity(ActivityType.CLIENT, c) for c in trip)
        routes.append(pyvrp.Route(data, activities, 0))
    return pyvrp.Solution(data, routes)


def reassign_trips(
    data: pyvrp.ProblemData, solution: pyvrp.Solution, rng: random.Random, attempts: int = 20
) -> pyvrp.Solution | None:
    """A feasible solution with the same trips dealt to the vehicles anew, or None.

    None when the fleet is not interchangeable (several vehicle types, other depots, shipments)
    or when no attempt gave a solution PyVRP finds feasible.
    """
    vehicle = _single_depot_type(data)
    if vehicle is None or not solution.is_feasible():
        return None
    trips = _trips(solution)
    for _ in range(attempts):
        dealt = _deal(data, vehicle, trips, rng)
        if dealt is not None:
            candidate = _solution(data, vehicle, dealt)
            if candidate.is_feasible():
                return candidate
    return None
