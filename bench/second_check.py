"""Benchmark: the cost per leg of the two independent checks on Tokyo Marunouchi legs.

    python -m bench.second_check [--legs 40] [--seed 7] [--repeats 3]

Plans legs between seeded random street points of the PLATEAU Marunouchi buildings
(../shared/data; the benchmark skips, exit 0, without them), then times, on every planned
leg's samples, the shapely verifier (`core.verify.verify_path`) and the FCL check
(`core.verify_fcl.fcl_check`), each the best of `--repeats` runs, and prints the medians per
leg and their ratio; also the one-off costs of the FCL scene: its boxes (made with the city's
index), the first check of each leg on a fresh scene (which builds the convex pieces of the
buildings near it) and, for comparison, all of the city's pieces at once. Both checks must pass
every leg (the planner already ran them; a disagreement is printed and fails the run).

Then `--random` seeded random polylines among the same buildings (three vertices in the
central square, 0-120 m up; most touch a building): the two checks must agree on every one
whose shapely clearance is not within `BAND_M` of the safety distance (the shapely bound's
slack), and the count of those near the boundary is printed.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time

import numpy as np
import shapely

from bench.sensitivity import DATA, load_marunouchi
from core.airspace.obstacles import ObstacleIndex
from core.leg.planner import plan_leg
from core.model import Building, LegResult, PlanningParams, Vehicle
from core.verify import PrismSet, verify_path
from core.verify_fcl import FclScene, fcl_check, fcl_scene_for

HALF_SIDE_M = 500.0
"""Leg ends lie in a square of this half side about the data's centre."""
MIN_LEG_M = 200.0
BAND_M = 0.05
"""Paths whose shapely clearance lies within this of r are left out of the agreement count."""
STREET_CLEARANCE_M = 12.0


def street_points(buildings: list[Building], count: int, seed: int) -> list[tuple[float, float]]:
    """Seeded random points at least `STREET_CLEARANCE_M` from every footprint."""
    tree = shapely.STRtree([b.footprint for b in buildings])
    rng = np.random.default_rng(seed)
    points: list[tuple[float, float]] = []
    while len(points) < count:
        x, y = (float(v) for v in rng.uniform(-HALF_SIDE_M, HALF_SIDE_M, size=2))
        near = tree.query(shapely.Point(x, y), predicate="dwithin", distance=STREET_CLEARANCE_M)
        if not len(near):
            points.append((x, y))
    return points


def best_ms(run: object, repeats: int) -> float:
    """The best of `repeats` timings of `run()` in milliseconds."""
    assert callable(run)
    timings = []
    for _ in range(repeats):
        began = time.perf_counter()
        run()
        timings.append(1000.0 * (time.perf_counter() - began))
    return min(timings)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--legs", type=int, default=40)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--random", type=int, default=500)
    args = parser.parse_args(argv)
    if not DATA.exists():
        print(f"skipped: {DATA} is not there")
        return 0
    buildings = load_marunouchi()
    index = ObstacleIndex(buildings)
    vehicle, params = Vehicle(), PlanningParams(time_budget_s=10.0)
    began = time.perf_counter()
    FclScene(PrismSet(buildings))
    boxes_s = time.perf_counter() - began
    everything = FclScene(PrismSet(buildings))
    began = time.perf_counter()
    everything.build_all()
    all_pieces_s = time.perf_counter() - began
    print(
        f"Marunouchi: {len(buildings)} buildings; FCL scene: boxes in {boxes_s:.2f} s, all "
        f"{len(everything)} convex pieces would take {all_pieces_s:.2f} s"
    )

    ends = street_points(buildings, 4 * args.legs, args.seed)
    legs: list[LegResult] = []
    for a, b in zip(ends[0::2], ends[1::2], strict=True):
        if len(legs) == args.legs:
            break
        if math.dist(a, b) < MIN_LEG_M:
            continue
        result = plan_leg((*a, 0.0), (*b, 0.0), index, vehicle, params)
        if isinstance(result, LegResult):
            legs.append(result)

    r = params.safety_distance_m
    fresh = ObstacleIndex(buildings)
    cold_ms = [best_ms(lambda leg=leg: fcl_check(leg.samples, fresh.prisms, r), 1) for leg in legs]
    shapely_ms, fcl_ms, samples, lengths = [], [], [], []
    disagreements = 0
    for leg in legs:
        report = verify_path(leg.samples, index.prisms, vertical_ends=True)
        clear = fcl_check(leg.samples, index.prisms, r).clear
        disagreements += (report.min_clearance_m >= r) != clear
        shapely_ms.append(
            best_ms(
                lambda leg=leg: verify_path(leg.samples, index.prisms, vertical_ends=True),
                args.repeats,
            )
        )
        fcl_ms.append(
            best_ms(lambda leg=leg: fcl_check(leg.samples, index.prisms, r), args.repeats)
        )
        samples.append(len(leg.samples))
        lengths.append(leg.length_m)
    if not legs:
        print("no leg planned")
        return 1
    shapely_median = statistics.median(shapely_ms)
    fcl_median = statistics.median(fcl_ms)
    print(
        f"{len(legs)} legs, median {statistics.median(lengths):.0f} m and "
        f"{statistics.median(samples):.0f} samples"
    )
    print(f"shapely verify_path: median {shapely_median:.2f} ms per leg")
    print(f"FCL check:           median {fcl_median:.2f} ms per leg")
    print(f"FCL / shapely:       {fcl_median / shapely_median:.2f}")
    print(
        f"FCL first check of each leg on a fresh scene (building its pieces near the leg): "
        f"median {statistics.median(cold_ms):.2f} ms; "
        f"{len(fcl_scene_for(fresh.prisms))} pieces built for {len(legs)} legs"
    )
    print(f"disagreements on planned legs: {disagreements}")
    disagreements += random_agreement(index, r, args.random, args.seed)
    return 1 if disagreements else 0


def random_agreement(index: ObstacleIndex, r: float, count: int, seed: int) -> int:
    """The disagreements of the two checks on `count` random polylines (see the docstring)."""
    rng = np.random.default_rng(seed + 1)
    clear = blocked = near = disagreements = 0
    for _ in range(count):
        start = rng.uniform([-HALF_SIDE_M, -HALF_SIDE_M, 0.0], [HALF_SIDE_M, HALF_SIDE_M, 120.0])
        path = start + np.cumsum(rng.uniform([-80, -80, -20], [80, 80, 20], size=(3, 3)), axis=0)
        path[:, 2] = np.clip(path[:, 2], 0.0, 150.0)
        clearance = verify_path(path, index.prisms, vertical_ends=False).min_clearance_m
        fcl_clear = fcl_check(path, index.prisms, r).clear
        if abs(clearance - r) < BAND_M:
            near += 1
            continue
        clear += clearance >= r
        blocked += clearance < r
        disagreements += (clearance >= r) != fcl_clear
    print(
        f"{count} random polylines: {clear} clear, {blocked} within r of a building, {near} "
        f"within {BAND_M} m of r (not counted); disagreements: {disagreements}"
    )
    return disagreements


if __name__ == "__main__":
    sys.exit(main())
