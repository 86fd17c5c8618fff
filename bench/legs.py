"""Benchmark: the start-to-goal leg of the paper's E1-E15 instances (Table 3), several seeds.

    python -m bench.legs [--seeds 3] [--strategy energy|paper|both] [--repeats 3]

Prints, per instance and seed: the planning time (median of the repeats, index built
beforehand and reused, as in the service), the path length over the straight line between
start and goal, the energy, the least clearance to the real buildings, and the decisions; then
the median, 95th percentile and maximum times. Vehicle and airspace as in the paper's Section
5.1.1: turning radius 10 m both ways, cruise 60 m, ceiling 90 m; fixed-wing reading (climb and
descent within the pitch limit) unless --vtol.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

from bench.scenarios import TABLE3, table3_instance
from core.airspace.obstacles import ObstacleIndex
from core.leg.planner import plan_leg
from core.model import LegResult, PlanningParams, Strategy, Vehicle


def _percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    k = max(0, min(len(ordered) - 1, math.ceil(q * len(ordered)) - 1))
    return ordered[k]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--strategy", choices=["energy", "paper", "both"], default="both")
    parser.add_argument("--vtol", action="store_true", help="vertical take-off and landing")
    parser.add_argument("--safety", type=float, default=5.0, help="safety distance r (m)")
    args = parser.parse_args()
    strategies = list(Strategy) if args.strategy == "both" else [Strategy(args.strategy)]
    vehicle = Vehicle(vertical_takeoff=args.vtol)
    params = PlanningParams(
        cruise_altitude_m=60.0,
        max_altitude_m=90.0,
        safety_distance_m=args.safety,
        time_budget_s=5.0,
    )
    times: dict[Strategy, list[float]] = {s: [] for s in strategies}
    failures: dict[Strategy, int] = {s: 0 for s in strategies}
    print(
        f"{'inst':5} {'seed':>4} {'strategy':8} {'time_ms':>8} {'len/straight':>12} "
        f"{'energy_wh':>9} {'clear_m':>7}  decisions"
    )
    for name in TABLE3:
        for seed in range(args.seeds):
            scenario = table3_instance(name, seed)
            index = ObstacleIndex(scenario.buildings)
            index.layer(params.safety_distance_m)
            _ = index.prisms
            straight = math.dist(scenario.start, scenario.goal)
            for strategy in strategies:
                runs = []
                result = None
                for _ in range(args.repeats):
                    t0 = time.perf_counter()
                    result = plan_leg(
                        scenario.start,
                        scenario.goal,
                        index,
                        vehicle,
                        params,
                        0.0,
                        strategy=strategy,
                    )
                    runs.append(time.perf_counter() - t0)
                elapsed = statistics.median(runs)
                times[strategy].append(elapsed)
                if isinstance(result, LegResult):
                    kinds = {}
                    for d in result.decisions:
                        kinds[d.action] = kinds.get(d.action, 0) + 1
                    summary = ", ".join(f"{k} x{v}" for k, v in sorted(kinds.items()))
                    print(
                        f"{name:5} {seed:4d} {strategy:8} {elapsed * 1e3:8.1f} "
                        f"{result.length_m / straight:12.4f} {result.energy_wh:9.2f} "
                        f"{result.report.min_clearance_m:7.2f}  {summary}"
                    )
                else:
                    failures[strategy] += 1
                    print(
                        f"{name:5} {seed:4d} {strategy:8} {elapsed * 1e3:8.1f} FAILED "
                        f"{result.reason.value if result else '?'}: "
                        f"{result.message if result else ''}"
                    )
    for strategy in strategies:
        t = times[strategy]
        print(
            f"\n{strategy}: {len(t)} legs, failures {failures[strategy]}; time median "
            f"{statistics.median(t) * 1e3:.1f} ms, p95 {_percentile(t, 0.95) * 1e3:.1f} ms, "
            f"max {max(t) * 1e3:.1f} ms"
        )


if __name__ == "__main__":
    main()
