"""Benchmark: legs in Tokyo Marunouchi with and without 100 random restriction volumes.

    python -m bench.restrictions [--legs 1000] [--volumes 100] [--seed 1207] [--budget 2]
                                 [--baseline REF]

Loads the PLATEAU buildings of ../shared/data (skipped cleanly without them), draws
`--volumes` restriction volumes (cylinders and polygons, 20-90 m across, floors at the ground,
30 or 50 m, ceilings at 40 or 80 m or unlimited; a third active only in a time window) and
`--legs` street-to-street legs of 150-900 m whose ends lie outside every volume. Each leg is
planned without restrictions (`plan_leg`) and departing at t = 0 with them
(`plan_leg_in_window`), with the same vehicle and budget. Prints the median and 95th
percentile planning time of each and their ratio (the target: a median at most 1.5 times),
how many legs each failed, and how many returned paths enter a volume active while they are
flown, judged by `entered_volumes` on the polyline (the target: none). The seeds are not
those of the tests. `--baseline REF` measures the same legs on the core of REF (from a
temporary worktree) at the same time, in a second process, and prints both.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import shapely

from bench.tokyo_plan import load_buildings, street_points
from core import (
    KeepOutVolume,
    LegResult,
    ObstacleIndex,
    PlanningParams,
    Restriction,
    Vehicle,
    active_volumes,
    entered_volumes,
    plan_leg,
    plan_leg_in_window,
    volume_holding,
)

REPO = Path(__file__).resolve().parents[1]
DATA = REPO / ".." / "shared" / "data"
MARUNOUCHI = DATA / "tokyo-marunouchi-buildings.geojson"
RADIUS_M = 600.0
FLOORS_M = (0.0, 0.0, 30.0, 50.0)
CEILINGS_M = (40.0, 80.0, math.inf, math.inf)


def random_restrictions(count: int, rng: np.random.Generator) -> list[Restriction]:
    """Cylinders and polygons (rotated rectangles and random convex hulls) over the extract,
    mixed floors and ceilings; a third active only from t = 0-600 s for 300-1800 s."""
    restrictions = []
    for k in range(count):
        x, y = rng.uniform(-RADIUS_M, RADIUS_M, 2)
        size = float(rng.uniform(10.0, 45.0))
        shape = rng.integers(3)
        if shape == 0:
            footprint = shapely.Point(x, y).buffer(size, quad_segs=8)
        elif shape == 1:
            footprint = shapely.affinity.rotate(
                shapely.box(x - size, y - size / 2, x + size, y + size / 2),
                float(rng.uniform(0, 180)),
            )
        else:
            points = rng.uniform(-size, size, (7, 2)) + np.array([x, y])
            footprint = shapely.convex_hull(shapely.multipoints(points))
        floor = float(rng.choice(FLOORS_M))
        ceiling = float(rng.choice([c for c in CEILINGS_M if c > floor]))
        volume = KeepOutVolume(footprint, floor, ceiling, f"v{k}")
        if rng.random() < 1 / 3:
            begin = float(rng.uniform(0.0, 600.0))
            restrictions.append(Restriction(volume, begin, begin + float(rng.uniform(300, 1800))))
        else:
            restrictions.append(Restriction(volume))
    return restrictions


def random_legs(
    buildings: list,
    count: int,
    volumes: list[KeepOutVolume],
    pad_m: float,
    rng: np.random.Generator,
) -> list[tuple[tuple[float, float, float], tuple[float, float, float]]]:
    """Street points outside every volume (with the pad), paired 150-900 m apart."""
    points = [
        p
        for p in street_points(buildings, 6 * count, pad_m + 2.0, RADIUS_M, rng)
        if volume_holding(p[0], p[1], volumes, pad_m + 1.0) is None
    ]
    legs = []
    while len(legs) < count:
        a, b = rng.choice(len(points), 2, replace=False)
        if 150.0 <= math.dist(points[a], points[b]) <= 900.0:
            legs.append(((*points[a], 0.0), (*points[b], 0.0)))
    return legs


def _p95(values: list[float]) -> float:
    ordered = sorted(values)
    return ordered[max(0, math.ceil(0.95 * len(ordered)) - 1)]


def _measure(args: argparse.Namespace) -> dict[str, Any]:
    """Plan every leg without and with the volumes: times, failures and paths through."""
    buildings = load_buildings(MARUNOUCHI)
    index = ObstacleIndex(buildings)
    vehicle = Vehicle()
    params = PlanningParams(time_budget_s=args.budget)
    index.layer(params.safety_distance_m)
    _ = index.prisms
    rng = np.random.default_rng(args.seed)
    restrictions = random_restrictions(args.volumes, rng)
    everything = [r.volume for r in restrictions]
    legs = random_legs(buildings, args.legs, everything, params.safety_distance_m, rng)
    free_s, kept_s = [], []
    free_failed = kept_failed = through = crossing = 0
    reasons: Counter[str] = Counter()
    for start, goal in legs:
        began = time.perf_counter()
        free = plan_leg(start, goal, index, vehicle, params)
        free_s.append(time.perf_counter() - began)
        began = time.perf_counter()
        kept, _ = plan_leg_in_window(start, goal, index, vehicle, params, 0.0, restrictions, 0.0)
        kept_s.append(time.perf_counter() - began)
        free_failed += not isinstance(free, LegResult)
        if not isinstance(kept, LegResult):
            kept_failed += 1
            reasons[kept.reason.value] += 1
            continue
        active = active_volumes(restrictions, 0.0, kept.duration_s, margin_s=0.0)
        through += bool(entered_volumes(kept.samples, active))
        if isinstance(free, LegResult):
            crossing += bool(entered_volumes(free.samples, active))
    return {
        "buildings": len(buildings),
        "volumes": len(restrictions),
        "windowed": sum(math.isfinite(r.active_from_s) for r in restrictions),
        "legs": len(legs),
        "free_s": free_s,
        "kept_s": kept_s,
        "free_failed": free_failed,
        "kept_failed": kept_failed,
        "reasons": dict(reasons.most_common()),
        "through": through,
        "crossing": crossing,
    }


def _both(args: argparse.Namespace) -> tuple[dict[str, Any], dict[str, Any]]:
    """The measurements on the core of `args.baseline` (from a temporary worktree) and on
    this tree's, run at the same time in two processes, so that a noisy machine slows both
    alike."""
    with tempfile.TemporaryDirectory(prefix="restrictions-") as scratch:
        tree = Path(scratch) / "baseline"
        subprocess.run(
            ["git", "-C", str(REPO), "worktree", "add", "--detach", str(tree), args.baseline],
            check=True,
            capture_output=True,
        )
        try:
            command = [
                sys.executable,
                str(Path(__file__).resolve()),
                "--worker",
                f"--legs={args.legs}",
                f"--volumes={args.volumes}",
                f"--seed={args.seed}",
                f"--budget={args.budget}",
            ]
            workers = [
                subprocess.Popen(
                    command,
                    stdout=subprocess.PIPE,
                    text=True,
                    env={**os.environ, "PYTHONPATH": str(root)},
                )
                for root in (tree, REPO)
            ]
            outputs = [worker.communicate()[0] for worker in workers]
        finally:
            subprocess.run(
                ["git", "-C", str(REPO), "worktree", "remove", "--force", str(tree)],
                check=True,
                capture_output=True,
            )
    before, after = (dict(json.loads(out.splitlines()[-1])) for out in outputs)
    return before, after


def _report(label: str, result: dict[str, Any], budget_s: float) -> None:
    free_s, kept_s = result["free_s"], result["kept_s"]
    free_median, kept_median = statistics.median(free_s), statistics.median(kept_s)
    reasons = ", ".join(f"{k} {v}" for k, v in result["reasons"].items())
    print(
        f"== {label}\n"
        f"Marunouchi: {result['buildings']} buildings, {result['volumes']} volumes "
        f"({result['windowed']} in time windows), {result['legs']} legs, budget {budget_s:g} s\n"
        f"without: median {free_median * 1e3:.1f} ms, p95 {_p95(free_s) * 1e3:.1f} ms, "
        f"{result['free_failed']} failed\n"
        f"with:    median {kept_median * 1e3:.1f} ms, p95 {_p95(kept_s) * 1e3:.1f} ms, "
        f"{result['kept_failed']} failed ({reasons})\n"
        f"median ratio {kept_median / free_median:.2f} (target <= 1.5); "
        f"{result['crossing']} of the unrestricted paths cross an active volume; "
        f"returned paths through an active volume: {result['through']} (target 0)"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--legs", type=int, default=1000)
    parser.add_argument("--volumes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=1207)
    parser.add_argument("--budget", type=float, default=2.0, help="time budget per leg (s)")
    parser.add_argument("--baseline", metavar="REF", help="also measure the core of REF")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if not MARUNOUCHI.exists():
        print(f"{MARUNOUCHI} is not there: skipped")
        return
    if args.worker:
        print(json.dumps(_measure(args)))
    elif args.baseline:
        before, after = _both(args)
        _report(f"baseline {args.baseline}", before, args.budget)
        _report("this tree", after, args.budget)
    else:
        _report("this tree", _measure(args), args.budget)


if __name__ == "__main__":
    main()
