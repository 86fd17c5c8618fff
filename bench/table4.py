"""Table 4 of the seed paper, reproduced against real baselines on the same verifier (issue 6).

    python -m bench.table4            # 3 seeds; RRT* 1 s and 5 s on every seed, 30 s on seed 0
    python -m bench.table4 --all      # every budget on every seed
    python -m bench.table4 --quick    # smoke run: E1, seed 0, tiny budgets

For each Table 3 instance (E1-E15) and seed, every planner of `bench.baselines.PLANNERS` plans
the start-to-goal leg; its samples are judged by `verify_path` + `violations` against the real
prisms, and a path that fails (or no path) is a failure, never a result. Energy is eq. 2
(corrected) with no payload; the gap of a run is measured against the best verified energy of
any planner on that instance and seed (the reference planner exists to make that best good).
Times are the planner's wall-clock time with the obstacle index built beforehand (as in the
service); verification is not timed.

Vehicle and airspace as in the paper's Section 5.1.1: turning radius 10 m both ways, cruise
60 m, ceiling 90 m, safety distance 5 m, fixed-wing reading (`vertical_takeoff=False`, climb and
descent within 30 degrees), which is also what OMPL's Vana space models.

Writes bench/out/table4.csv, bench/out/fig9_energy_time.png (energy and time per instance,
the paper's Fig. 9) and bench/out/fig10_paths.png (our paths over the buildings, Fig. 10).
"""

from __future__ import annotations

import argparse
import csv
import math
import statistics
import time
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from bench.baselines import HAVE_OMPL, PLANNERS, judge
from bench.scenarios import TABLE3, Scenario, table3_instance
from core.airspace.obstacles import ObstacleIndex
from core.energy import path_energy_wh
from core.model import FloatArray, PlanningParams, Vehicle

OUT = Path(__file__).resolve().parent / "out"
CSV_COLUMNS = (
    "instance",
    "seed",
    "algorithm",
    "budget_s",
    "energy_wh",
    "gap_pct",
    "time_s",
    "failed",
    "reason",
)
BUDGETS_S = {
    "ours": 5.0,
    "paper": 5.0,
    "tg3d": 5.0,
    "sas": 20.0,
    "apf": 10.0,
    "rrtconnect": 10.0,
    "reference": 300.0,
}
"""Time budgets of the planners that have no budget sweep (the deterministic ones stop far
earlier; the budget only bounds a pathological case)."""
RRT_BUDGETS_S = (1.0, 5.0, 30.0)
FIRST_SEED_ONLY_S = 30.0
"""By default, RRT* at this budget runs on the first seed only (the 30-minute target)."""
FIG10_INSTANCES = ("E1", "E5", "E10", "E15")


@dataclass(frozen=True)
class Run:
    instance: str
    seed: int
    algorithm: str
    budget_s: float
    energy_wh: float
    time_s: float
    reason: str
    samples: FloatArray | None

    @property
    def failed(self) -> bool:
        return bool(self.reason)


def _jobs(
    seed: int,
    budgets: dict[str, float],
    rrt_budgets: tuple[float, ...],
    every_seed: bool,
    first_seed: int,
) -> list[tuple[str, str, float]]:
    """(label, planner, budget) for one instance and seed."""
    jobs = [
        (name, name, budgets[name])
        for name in ("ours", "paper", "tg3d", "sas", "apf", "rrtconnect")
    ]
    for budget in rrt_budgets:
        if budget >= FIRST_SEED_ONLY_S and not every_seed and seed != first_seed:
            continue
        jobs.append((f"rrtstar_{budget:g}s", "rrtstar", budget))
    jobs.append(("reference", "reference", budgets["reference"]))
    if not HAVE_OMPL:
        jobs = [j for j in jobs if j[1] not in ("rrtstar", "rrtconnect")]
    return jobs


def _run(
    label: str,
    planner: str,
    budget: float,
    scenario: Scenario,
    seed: int,
    index: ObstacleIndex,
    vehicle: Vehicle,
    params: PlanningParams,
) -> Run:
    began = time.perf_counter()
    try:
        samples = PLANNERS[planner](scenario.start, scenario.goal, index, vehicle, params, budget)
        error = ""
    except Exception as exc:  # a crashing baseline is a failure, not the end of the table
        samples, error = None, f"raised {type(exc).__name__}: {exc}"
    elapsed = time.perf_counter() - began
    broken = [error] if error else judge(samples, index, vehicle, params)
    energy = (
        path_energy_wh(samples, vehicle, 0.0) if samples is not None and not broken else (math.nan)
    )
    return Run(
        scenario.name,
        seed,
        label,
        budget,
        energy,
        elapsed,
        "; ".join(broken)[:200],
        samples if not broken else None,
    )


def _gaps(runs: list[Run]) -> dict[int, float]:
    """Gap (%) of each successful run to the best verified energy of its instance and seed."""
    best: dict[tuple[str, int], float] = {}
    for run in runs:
        if not run.failed:
            key = (run.instance, run.seed)
            best[key] = min(best.get(key, math.inf), run.energy_wh)
    return {
        id(run): 100.0 * (run.energy_wh / best[(run.instance, run.seed)] - 1.0)
        for run in runs
        if not run.failed
    }


def _mean(values: list[float]) -> float:
    return statistics.fmean(values) if values else math.nan


def _table(runs: list[Run], gaps: dict[int, float], instances: list[str], labels: list[str]) -> str:
    cell: dict[tuple[str, str], list[Run]] = defaultdict(list)
    for run in runs:
        cell[(run.instance, run.algorithm)].append(run)
    width = max(9, *(len(label) for label in labels)) + 1
    lines = []
    for title, value, fmt in (
        (
            "Energy (Wh, mean over verified runs)",
            lambda rs: _mean([r.energy_wh for r in rs if not r.failed]),
            "{:.2f}",
        ),
        (
            "Gap to the best (%, mean over verified runs)",
            lambda rs: _mean([gaps[id(r)] for r in rs if not r.failed]),
            "{:.2f}",
        ),
        ("Time (s, mean)", lambda rs: _mean([r.time_s for r in rs]), "{:.3f}"),
        ("Failures (of runs)", None, ""),
    ):
        lines.append(f"\n{title}")
        lines.append("inst " + "".join(f"{label:>{width}}" for label in labels))
        for instance in instances:
            row = f"{instance:5}"
            for label in labels:
                rs = cell.get((instance, label), [])
                if not rs:
                    text = "-"
                elif value is None:
                    text = f"{sum(r.failed for r in rs)}/{len(rs)}"
                else:
                    v = value(rs)
                    text = fmt.format(v) if math.isfinite(v) else "fail"
                row += f"{text:>{width}}"
            lines.append(row)
    lines.append("\nMean gap (%) over all verified runs, and failures:")
    for label in labels:
        rs = [r for r in runs if r.algorithm == label]
        g = [gaps[id(r)] for r in rs if not r.failed]
        lines.append(
            f"  {label:14} gap {_mean(g):7.2f} %   max {max(g, default=math.nan):7.2f} %"
            f"   failures {sum(r.failed for r in rs)}/{len(rs)}"
            f"   time median {statistics.median([r.time_s for r in rs]):.3f} s"
        )
    return "\n".join(lines)


def _rrt_ratio(runs: list[Run]) -> str:
    """Per instance and seed where RRT* at its largest budget ran: its time over ours and
    whose energy is lower."""
    star = [r for r in runs if r.algorithm.startswith("rrtstar_")]
    if not star:
        return ""
    top = max(r.budget_s for r in star)
    ours = {(r.instance, r.seed): r for r in runs if r.algorithm == "ours"}
    lines = [f"\nRRT* {top:g} s against ours (time ratio = RRT* time / our time):"]
    wins = total = 0
    for r in star:
        if r.budget_s != top or (r.instance, r.seed) not in ours:
            continue
        o = ours[(r.instance, r.seed)]
        total += 1
        better = (not o.failed) and (r.failed or o.energy_wh < r.energy_wh)
        wins += better
        rrt = "fail" if r.failed else f"{r.energy_wh:.2f}"
        mine = "fail" if o.failed else f"{o.energy_wh:.2f}"
        lines.append(
            f"  {r.instance:4} seed {r.seed}: ratio {r.time_s / o.time_s:9.0f}  "
            f"(ours {o.time_s * 1e3:.1f} ms = {100 * o.time_s / r.time_s:.3f} % of "
            f"its time)  energy ours {mine} vs RRT* {rrt}  "
            f"{'ours lower' if better else 'RRT* lower or equal'}"
        )
    lines.append(f"  ours lower on {wins}/{total}")
    return "\n".join(lines)


def _write_csv(path: Path, runs: list[Run], gaps: dict[int, float]) -> None:
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(CSV_COLUMNS)
        for r in runs:
            gap = gaps.get(id(r), math.nan)
            writer.writerow(
                [
                    r.instance,
                    r.seed,
                    r.algorithm,
                    f"{r.budget_s:g}",
                    "" if r.failed else f"{r.energy_wh:.4f}",
                    "" if r.failed else f"{gap:.4f}",
                    f"{r.time_s:.5f}",
                    int(r.failed),
                    r.reason,
                ]
            )


def _plots(
    out: Path,
    runs: list[Run],
    instances: list[str],
    labels: list[str],
    scenarios: dict[str, Scenario],
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import PolyCollection

    fig, (ax_e, ax_t) = plt.subplots(2, 1, figsize=(12, 8), sharex=True)
    x = np.arange(len(instances))
    for label in labels:
        energy, times = [], []
        for instance in instances:
            rs = [r for r in runs if r.instance == instance and r.algorithm == label]
            energy.append(_mean([r.energy_wh for r in rs if not r.failed]))
            times.append(_mean([r.time_s for r in rs]))
        ax_e.plot(x, energy, marker="o", label=label)
        ax_t.plot(x, times, marker="o", label=label)
    ax_e.set_ylabel("energy (Wh), verified runs")
    ax_t.set_ylabel("time (s)")
    ax_t.set_yscale("log")
    ax_t.set_xticks(x, instances)
    ax_e.legend(ncol=5, fontsize=8)
    ax_e.set_title("Table 3 instances: energy and planning time (cf. the paper's Fig. 9)")
    fig.tight_layout()
    fig.savefig(out / "fig9_energy_time.png", dpi=120)
    plt.close(fig)

    shown = [name for name in FIG10_INSTANCES if name in scenarios]
    if not shown:
        return
    fig, axes = plt.subplots(1, len(shown), figsize=(5 * len(shown), 5), squeeze=False)
    for ax, name in zip(axes[0], shown, strict=True):
        scenario = scenarios[name]
        polygons, heights = [], []
        for b in scenario.buildings:
            for poly in getattr(b.footprint, "geoms", [b.footprint]):
                polygons.append(np.asarray(poly.exterior.coords))
                heights.append(b.height_m)
        collection = PolyCollection(
            polygons, array=np.asarray(heights), cmap="Greys", edgecolors="k", linewidths=0.3
        )
        ax.add_collection(collection)
        run = next(
            (
                r
                for r in runs
                if r.instance == name and r.algorithm == "ours" and r.samples is not None
            ),
            None,
        )
        if run is not None and run.samples is not None:
            s = run.samples
            points = ax.scatter(s[:, 0], s[:, 1], c=s[:, 2], s=1, cmap="viridis")
            fig.colorbar(points, ax=ax, label="altitude (m)", shrink=0.7)
        ax.plot(*scenario.start[:2], "ks")
        ax.plot(*scenario.goal[:2], "r*")
        ax.set_xlim(0, scenario.size_m)
        ax.set_ylim(0, scenario.size_m)
        ax.set_aspect("equal")
        ax.set_title(f"{name} seed {run.seed if run else '-'}: ours")
    fig.tight_layout()
    fig.savefig(out / "fig10_paths.png", dpi=120)
    plt.close(fig)


def _weight(planner: str, budget: float) -> float:
    """Estimated seconds of a run, for the progress bar: RRT* uses its whole budget, the
    others about 0.1 s."""
    return budget if planner == "rrtstar" else 0.1


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--instances", nargs="*", default=list(TABLE3))
    parser.add_argument("--all", action="store_true", help="every RRT* budget on every seed")
    parser.add_argument(
        "--quick",
        action="store_true",
        help="smoke run: E1, seed 0, tiny budgets (override with --instances / --rrt-budgets)",
    )
    parser.add_argument("--rrt-budgets", type=float, nargs="*", default=None)
    parser.add_argument("--reference-budget", type=float, default=None)
    parser.add_argument("--out", type=Path, default=OUT)
    parser.add_argument("--no-plots", action="store_true")
    args = parser.parse_args(argv)
    instances = args.instances
    seeds = list(range(args.seeds))
    rrt_budgets = RRT_BUDGETS_S
    budgets = dict(BUDGETS_S)
    if args.quick:
        if args.instances == list(TABLE3):
            instances = ["E1"]
        seeds = [0]
        rrt_budgets = (1.0,)
        budgets.update(sas=5.0, apf=5.0, rrtconnect=2.0, reference=20.0)
    if args.rrt_budgets is not None:
        rrt_budgets = tuple(args.rrt_budgets)
    if args.reference_budget is not None:
        budgets["reference"] = args.reference_budget
    vehicle = Vehicle(vertical_takeoff=False)
    params = PlanningParams(cruise_altitude_m=60.0, max_altitude_m=90.0, safety_distance_m=5.0)
    args.out.mkdir(parents=True, exist_ok=True)

    plan = [
        (name, seed, job)
        for name in instances
        for seed in seeds
        for job in _jobs(seed, budgets, rrt_budgets, args.all, seeds[0])
    ]
    runs: list[Run] = []
    scenarios: dict[str, Scenario] = {}
    indexes: dict[tuple[str, int], ObstacleIndex] = {}
    with tqdm(
        total=sum(_weight(job[1], job[2]) for _, _, job in plan),
        unit="s",
        desc="table4",
        bar_format="{l_bar}{bar}| {n:.0f}/{total:.0f} est. s [{elapsed}<{remaining}]{postfix}",
    ) as bar:
        for name, seed, (label, planner, budget) in plan:
            key = (name, seed)
            if key not in indexes:
                indexes.clear()
                scenario = table3_instance(name, seed)
                if seed == seeds[0]:
                    scenarios[name] = scenario
                index = ObstacleIndex(scenario.buildings)
                index.layer(params.safety_distance_m)
                _ = index.prisms
                indexes[key] = index
            scenario = scenarios.get(name) if seed == seeds[0] else table3_instance(name, seed)
            assert scenario is not None
            runs.append(_run(label, planner, budget, scenario, seed, indexes[key], vehicle, params))
            bar.set_postfix_str(f"{name} s{seed} {label}")
            bar.update(_weight(planner, budget))
    gaps = _gaps(runs)
    labels = list(dict.fromkeys(r.algorithm for r in runs))
    print(_table(runs, gaps, instances, labels))
    print(_rrt_ratio(runs))
    _write_csv(args.out / "table4.csv", runs, gaps)
    if not args.no_plots:
        _plots(args.out, runs, instances, labels, scenarios)
    print(
        f"\nwrote {args.out / 'table4.csv'}"
        + (
            ""
            if args.no_plots
            else f", {args.out / 'fig9_energy_time.png'}, {args.out / 'fig10_paths.png'}"
        )
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
