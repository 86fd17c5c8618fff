"""The shared obstacle structures driven from 8 threads at once (issue 10, item 2): results
equal the single-threaded ones, and nothing crashes.

Before, a layer's exact zones were prepared once and shared, and a city's coverage was a
shared prepared polygon: GEOS builds a prepared polygon's indexes lazily on first use, and two
threads doing that at once corrupt the heap ("corrupted size vs. prev_size", "unaligned tcache
chunk detected") and abort the process. Each round starts from fresh structures, so that every
lazy first use happens in all threads at once."""

from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np
import shapely
from shapely.geometry import Point, box

from core import (
    Building,
    LegResult,
    ObstacleIndex,
    PlanningParams,
    Vehicle,
    building_coverage,
    path_exit,
    plan_leg,
    points_outside,
    verify_path,
)
from core.airspace.prepared import prepared_copy

THREADS = 8
ROUNDS = 2
FIRST_USE_ROUNDS = 15
SAFETY_M = 5.0


def _buildings() -> list[Building]:
    rng = np.random.default_rng(7)
    found = [Building(box(-40, 8, 40, 30), 40.0, "beside-start")]
    for k, (x, y) in enumerate(rng.uniform(-400, 400, (40, 2))):
        if abs(x) < 60 and abs(y) < 60:
            continue
        shape = Point(x, y).buffer(rng.uniform(8, 30), quad_segs=12) if k % 2 else None
        shape = shape or box(x, y, x + rng.uniform(10, 60), y + rng.uniform(10, 60))
        found.append(Building(shape, float(rng.uniform(20, 120)), f"b{k}"))
    return found


BUILDINGS = _buildings()
PATHS = [
    np.column_stack(
        [
            np.linspace(-450, 450, 900),
            np.linspace(-300 + 60 * k, 300 - 40 * k, 900),
            np.full(900, z),
        ]
    )
    for k, z in enumerate((10.0, 35.0, 60.0, 90.0, 130.0))
]


def _workload(index: ObstacleIndex, coverage: Any) -> list[Any]:
    """Everything the planner and the service ask of the shared structures, once."""
    layer = index.layer(SAFETY_M)
    every = list(range(len(layer)))
    out: list[Any] = []
    for samples in PATHS:
        out.append(layer.exact_samples_conflict(samples, every, 0.75))
        out.append(layer.first_point_conflict(samples, 0.75, 0.75))
        out.append(
            [
                layer.exact_segment_conflict(a, b, every, 0.75)
                for a, b in zip(samples[::90], samples[45::90], strict=False)
            ]
        )
        out.append([h.envelope for h in layer.segment_conflicts(samples[0], samples[-1], 3.0, 1.0)])
        report = verify_path(samples, index.prisms, vertical_ends=False)
        out.append((report.min_clearance_m, report.nearest_building_id))
        out.append(points_outside(coverage, samples[:, 0], samples[:, 1]).tolist())
        out.append(path_exit(coverage, samples))
    leg = plan_leg(
        (0.0, 0.0, 0.0),
        (300.0, 250.0, 0.0),
        index,
        Vehicle(vertical_takeoff=False),
        PlanningParams(safety_distance_m=SAFETY_M, time_budget_s=30.0),
    )
    assert isinstance(leg, LegResult), leg
    out.append(leg.samples.round(9).tolist())
    return out


def _fresh() -> tuple[ObstacleIndex, Any]:
    coverage = building_coverage([b.footprint for b in BUILDINGS], 20.0)
    return ObstacleIndex(BUILDINGS), coverage


def test_eight_threads_on_shared_structures_agree_with_one() -> None:
    expected = _workload(*_fresh())
    for _ in range(ROUNDS):
        index, coverage = _fresh()
        start = threading.Barrier(THREADS)

        def run(
            _: int,
            index: ObstacleIndex = index,
            coverage: Any = coverage,
            start: threading.Barrier = start,
        ) -> list[Any]:
            start.wait()
            return _workload(index, coverage)

        with ThreadPoolExecutor(THREADS) as pool:
            results = list(pool.map(run, range(THREADS)))
        assert all(result == expected for result in results)
        assert not shapely.is_prepared(coverage), "a shared coverage must never be prepared"


def test_no_prepared_geometry_is_shared_between_threads() -> None:
    """What the crash needs, checked directly: after use from two threads, the shared
    coverage and footprints are still unprepared and each thread holds its own exact zones."""
    index, coverage = _fresh()
    _workload(index, coverage)
    layer = index.layer(SAFETY_M)
    with ThreadPoolExecutor(1) as pool:
        theirs = pool.submit(lambda: [layer.exact_zone(e, 0.75) for e in range(len(layer))])
        their_zones = theirs.result()
    mine = [layer.exact_zone(e, 0.75) for e in range(len(layer))]
    assert all(a is not b and a.equals(b) for a, b in zip(mine, their_zones, strict=True))
    assert not shapely.is_prepared(coverage)
    assert not shapely.is_prepared(np.array([b.footprint for b in index.buildings])).any()


def test_first_uses_from_all_threads_at_once_do_not_crash() -> None:
    """Fresh zones and coverage, first used by 8 threads at the same moment, many times: the
    old shared preparation aborted this within a few dozen rounds."""
    rng = np.random.default_rng(3)
    circles = [
        Building(Point(x, y).buffer(25, quad_segs=16), 50.0, f"c{k}")
        for k, (x, y) in enumerate(rng.uniform(-500, 500, (60, 2)))
    ]
    samples = np.column_stack([rng.uniform(-500, 500, (1500, 2)), np.full(1500, 20.0)])
    for _ in range(FIRST_USE_ROUNDS):
        layer = ObstacleIndex(circles).layer(SAFETY_M)
        coverage = building_coverage([b.footprint for b in circles], 20.0)
        start = threading.Barrier(THREADS)

        def run(
            _: int, layer: Any = layer, coverage: Any = coverage, start: Any = start
        ) -> tuple[Any, ...]:
            start.wait()
            return (
                layer.exact_samples_conflict(samples, range(len(layer)), 0.75),
                points_outside(coverage, samples[:, 0], samples[:, 1]).tolist(),
                path_exit(coverage, samples[:200]),
            )

        with ThreadPoolExecutor(THREADS) as pool:
            results = list(pool.map(run, range(THREADS)))
        assert all(result == results[0] for result in results)


def test_each_thread_gets_its_own_prepared_copy() -> None:
    coverage = building_coverage([b.footprint for b in BUILDINGS], 20.0)
    assert coverage is not None
    mine = prepared_copy(coverage)
    assert mine is prepared_copy(coverage) and shapely.is_prepared(mine)
    assert shapely.equals_exact(mine, coverage, tolerance=0.0)
    with ThreadPoolExecutor(1) as pool:
        theirs = pool.submit(prepared_copy, coverage).result()
    assert theirs is not mine and not shapely.is_prepared(coverage)
