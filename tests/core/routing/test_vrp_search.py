"""search_vrp on a tiny fleet problem with time windows, release times and reloads."""

from __future__ import annotations

import math
import random
from collections.abc import Iterator

import pytest
import pyvrp
from hypothesis import given, settings
from hypothesis import strategies as st
from pyvrp.stop import MaxIterations

from core.routing import vrp_search, vrp_trips
from core.routing.vrp_search import search_vrp
from core.routing.vrp_trips import reassign_trips

# (x, y, demand, window start, window end, release time) of each client.
CLIENTS = [
    (10, 0, 4, 0, 400, 0),
    (0, 12, 5, 0, 400, 0),
    (-9, 3, 3, 50, 500, 30),
    (5, -11, 6, 0, 300, 0),
    (14, 9, 4, 100, 600, 80),
    (-6, -8, 5, 0, 600, 120),
    (3, 15, 2, 150, 700, 0),
    (-12, -2, 6, 200, 800, 150),
]
CAPACITY = 10  # below the total demand of 35: every vehicle must reload at the depot


def tiny_problem() -> pyvrp.ProblemData:
    """Two vehicles of capacity 10 for 8 clients: several trips each, windows to respect."""
    model = pyvrp.Model()
    points = [model.add_location(0, 0)]
    depot = model.add_depot(points[0], tw_late=2000)
    for x, y, demand, early, late, release in CLIENTS:
        point = model.add_location(x, y)
        points.append(point)
        model.add_client(
            point,
            delivery=demand,
            service_duration=5,
            tw_early=early,
            tw_late=late,
            release_time=release,
        )
    model.add_vehicle_type(num_available=2, capacity=CAPACITY, tw_late=2000, reload_depots=[depot])
    for a in points:
        for b in points:
            d = round(math.hypot(a.x - b.x, a.y - b.y))
            model.add_edge(a, b, distance=d, duration=d)
    return model.data()


def test_feasible_with_reloads() -> None:
    solution = search_vrp(tiny_problem(), budget_s=30.0, seed=3, max_iterations=300)
    assert solution.is_feasible()
    assert solution.is_complete()
    assert solution.num_clients() == len(CLIENTS)
    assert solution.num_trips() > solution.num_routes()  # the capacity forces reloads
    for route in solution.routes():
        for visit in route.schedule():
            if visit.is_client():
                client = tiny_problem().client(visit.idx)
                assert client.tw_early <= visit.start_time <= client.tw_late


@pytest.fixture
def side_runs(monkeypatch: pytest.MonkeyPatch) -> list[pyvrp.Solution]:
    """The result of every side run of the searches run in the test, in order."""
    results: list[pyvrp.Solution] = []
    original = vrp_search._run

    def recording(*args: object, **kwargs: object) -> pyvrp.Solution:
        result = original(*args, **kwargs)  # type: ignore[arg-type]
        results.append(result)
        return result

    monkeypatch.setattr(vrp_search, "_run", recording)
    return results


@pytest.fixture
def backbones(monkeypatch: pytest.MonkeyPatch) -> list[pyvrp.Solution]:
    """The best solution of the backbone of every search run in the test, in order."""
    results: list[pyvrp.Solution] = []
    original = vrp_search._backbone

    def recording(*args: object, **kwargs: object) -> pyvrp.IteratedLocalSearch:
        ils = original(*args, **kwargs)  # type: ignore[arg-type]
        run = ils.run

        def recorded_run(*a: object, **k: object) -> pyvrp.Result:
            result = run(*a, **k)  # type: ignore[arg-type]
            results.append(result.best)
            return result

        ils.run = recorded_run  # type: ignore[method-assign]
        return ils

    monkeypatch.setattr(vrp_search, "_backbone", recording)
    return results


@pytest.mark.parametrize("seed", [0, 7])
def test_backbone_is_pyvrp_alone(
    seed: int, backbones: list[pyvrp.Solution], side_runs: list[pyvrp.Solution]
) -> None:
    """The side runs leave PyVRP's trajectory alone: after n iterations the backbone's best is
    exactly what `pyvrp.solve` finds with the same seed and n iterations."""
    data = tiny_problem()
    best = search_vrp(data, budget_s=30.0, seed=seed, max_iterations=200)
    alone = pyvrp.solve(data, stop=MaxIterations(200), seed=seed, collect_stats=False).best
    assert len(side_runs) == len(vrp_search.SIDE_RUN_AT)
    assert backbones == [alone]
    assert best.is_feasible()
    assert best.distance_cost() <= alone.distance_cost()


def test_answer_is_the_best_of_backbone_and_side_runs(
    backbones: list[pyvrp.Solution], side_runs: list[pyvrp.Solution]
) -> None:
    for seed in range(3):
        backbones.clear()
        side_runs.clear()
        best = search_vrp(tiny_problem(), budget_s=30.0, seed=seed, max_iterations=60)
        assert best.is_feasible()
        candidates = [s for s in [*backbones, *side_runs] if s.is_feasible()]
        assert best.distance_cost() == min(s.distance_cost() for s in candidates)


def test_budget_is_a_deadline(monkeypatch: pytest.MonkeyPatch) -> None:
    """A fake clock ticking 0.01 s per reading: no phase runs past start + budget."""

    def ticks() -> Iterator[float]:
        now = 1000.0
        while True:
            yield now
            now += 0.01

    clock = ticks()
    readings: list[float] = []

    def monotonic() -> float:
        readings.append(next(clock))
        return readings[-1]

    monkeypatch.setattr(vrp_search.time, "monotonic", monotonic)
    solution = search_vrp(tiny_problem(), budget_s=0.5, seed=0)
    assert solution.is_feasible()
    assert readings[-1] <= 1000.0 + 0.5 + 0.02


def test_rejects_a_budget_that_is_not_positive() -> None:
    with pytest.raises(ValueError, match="budget_s"):
        search_vrp(tiny_problem(), budget_s=0.0)
    with pytest.raises(ValueError, match="max_iterations"):
        search_vrp(tiny_problem(), budget_s=1.0, max_iterations=0)


def _trip_set(solution: pyvrp.Solution) -> set[tuple[int, ...]]:
    return set(vrp_trips._trips(solution))


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000))
def test_reassigned_trips_keep_cost_and_trips(seed: int) -> None:
    data = tiny_problem()
    start = search_vrp(data, budget_s=30.0, seed=1, max_iterations=40)
    again = reassign_trips(data, start, random.Random(seed))
    assert again is not None  # two vehicles, a long shift: some dealing always fits
    assert again.is_feasible()
    assert again.distance() == start.distance()
    assert _trip_set(again) == _trip_set(start)


def test_no_reassignment_for_a_mixed_fleet() -> None:
    data = tiny_problem()
    vehicle = data.vehicle_type(0)
    mixed = data.replace(
        vehicle_types=[vehicle.replace(num_available=1), vehicle.replace(num_available=1)]
    )
    start = search_vrp(mixed, budget_s=30.0, seed=1, max_iterations=40)
    assert start.is_feasible()
    assert reassign_trips(mixed, start, random.Random(0)) is None
