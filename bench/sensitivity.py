"""Tables 5 and 6 of the seed paper on real buildings: Tokyo Marunouchi (PLATEAU heights).

    python -m bench.sensitivity [--quick]

A fixed multi-stop job (a depot, 5 customers, 5 charging stations, drawn once with a fixed
seed among street-level points that keep 17 m from every building, so that every safety
distance of the sweep is feasible at every stop) is planned with `core.routing.plan_deliveries`:
- Table 5: total energy against the safety distance r = 1..15 m (cruise 80 m, the paper's case);
- Table 6: total energy against the cruise altitude 50..190 m in 10 m steps (r = 5 m);
each with fly-over allowed and without it. Ceiling 200 m; turning radius 1 m both ways, as in
the paper's real case (its ref. [58]); vertical take-off and landing (a delivery multicopter).
Buildings are those within `WINDOW_PAD_M` of the job's area, so the index stays small.

Prints both tables and writes bench/out/sensitivity.csv and bench/out/fig14_15_sensitivity.png.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import shapely
from pyproj import Transformer
from shapely.geometry import MultiPolygon, Polygon, shape

from core.airspace.obstacles import ObstacleIndex
from core.model import Building, PlanningParams, Vehicle
from core.routing import ChargingStation, Customer, DeliveryJob, RoutingOptions, plan_deliveries

DATA = (
    Path(__file__).resolve().parents[2] / "shared" / "data" / "tokyo-marunouchi-buildings.geojson"
)
OUT = Path(__file__).resolve().parent / "out"
JOB_HALF_SIDE_M = 500.0
"""The job's stops lie in a square of this half side about the data's centre."""
WINDOW_PAD_M = 300.0
STOP_CLEARANCE_M = 17.0
DEFAULT_HEIGHT_M = 30.0
SEED = 2024


def load_marunouchi() -> list[Building]:
    """Buildings of the GeoJSON file in local metres (azimuthal equidistant about its centre);
    invalid outlines repaired, a missing height taken as `DEFAULT_HEIGHT_M`."""
    features = json.loads(DATA.read_text())["features"]
    geometries = [shape(f["geometry"]) for f in features]
    lon0, lat0 = shapely.union_all([g.envelope for g in geometries]).centroid.coords[0]
    to_local = Transformer.from_crs(
        "EPSG:4326", f"+proj=aeqd +lat_0={lat0} +lon_0={lon0} +datum=WGS84 +units=m", always_xy=True
    )
    buildings = []
    for i, (feature, geometry) in enumerate(zip(features, geometries, strict=True)):
        local = shapely.make_valid(
            shapely.transform(
                geometry, lambda xy: np.column_stack(to_local.transform(xy[:, 0], xy[:, 1]))
            )
        )
        parts = [
            g for g in getattr(local, "geoms", [local]) if isinstance(g, Polygon) and g.area > 0.01
        ]
        if not parts:
            continue
        footprint = parts[0] if len(parts) == 1 else MultiPolygon(parts)
        if not shapely.is_valid(footprint):
            footprint = footprint.buffer(0)
        height = feature["properties"].get("measuredHeight")
        height_m = (
            float(height) if height not in (None, "") and float(height) > 0 else (DEFAULT_HEIGHT_M)
        )
        buildings.append(Building(footprint, height_m, str(i)))
    return buildings


def fixed_job(buildings: list[Building]) -> DeliveryJob:
    """Depot, 5 customers and 5 stations at seeded random street points."""
    tree = shapely.STRtree([b.footprint for b in buildings])
    rng = np.random.default_rng(SEED)
    points: list[tuple[float, float]] = []
    while len(points) < 11:
        x, y = rng.uniform(-JOB_HALF_SIDE_M, JOB_HALF_SIDE_M, size=2)
        if len(tree.query(shapely.Point(x, y), predicate="dwithin", distance=STOP_CLEARANCE_M)):
            continue
        if any(math.dist((x, y), p) < 100.0 for p in points):
            continue
        points.append((float(x), float(y)))
    customers = tuple(Customer(f"c{i}", *points[1 + i], payload_kg=1.0) for i in range(5))
    stations = tuple(ChargingStation(f"s{i}", *points[6 + i]) for i in range(5))
    return DeliveryJob(points[0][0], points[0][1], customers, stations)


def _energy(
    job: DeliveryJob, index: ObstacleIndex, vehicle: Vehicle, params: PlanningParams
) -> tuple[float, int, float]:
    began = time.perf_counter()
    plan = plan_deliveries(job, index, vehicle, params, RoutingOptions(time_budget_s=120.0))
    return plan.total_energy_wh, len(plan.unserved), time.perf_counter() - began


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="three values per sweep")
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args(argv)
    buildings = load_marunouchi()
    window = shapely.box(
        -JOB_HALF_SIDE_M - WINDOW_PAD_M,
        -JOB_HALF_SIDE_M - WINDOW_PAD_M,
        JOB_HALF_SIDE_M + WINDOW_PAD_M,
        JOB_HALF_SIDE_M + WINDOW_PAD_M,
    )
    buildings = [b for b in buildings if b.footprint.intersects(window)]
    job = fixed_job(buildings)
    index = ObstacleIndex(buildings)
    vehicle = Vehicle(min_turn_radius_m=1.0, min_vertical_radius_m=1.0)
    base = PlanningParams(
        cruise_altitude_m=80.0, max_altitude_m=200.0, safety_distance_m=5.0, time_budget_s=10.0
    )
    safeties = [1.0, 8.0, 15.0] if args.quick else [float(r) for r in range(1, 16)]
    cruises = [50.0, 120.0, 190.0] if args.quick else [float(h) for h in range(50, 200, 10)]
    rows: list[tuple[str, float, bool, float, int, float]] = []
    print(f"{len(buildings)} buildings; depot ({job.depot_x_m:.0f}, {job.depot_y_m:.0f})")
    for table, values, field in (
        ("table5_safety_m", safeties, "safety_distance_m"),
        ("table6_cruise_m", cruises, "cruise_altitude_m"),
    ):
        print(
            f"\n{table:16} {'no fly-over Wh':>15} {'3DE-PP Wh':>12} {'unserved':>9} {'time s':>7}"
        )
        for value in values:
            results = []
            for fly_over in (False, True):
                params = replace(base, allow_fly_over=fly_over, **{field: value})
                energy, unserved, elapsed = _energy(job, index, vehicle, params)
                rows.append((table, value, fly_over, energy, unserved, elapsed))
                results.append((energy, unserved, elapsed))
            print(
                f"{value:16g} {results[0][0]:15.3f} {results[1][0]:12.3f} "
                f"{results[0][1]:>4}/{results[1][1]:<4} {results[0][2] + results[1][2]:7.1f}",
                flush=True,
            )
    args.out.mkdir(parents=True, exist_ok=True)
    with (args.out / "sensitivity.csv").open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(("table", "value", "fly_over", "energy_wh", "unserved", "time_s"))
        writer.writerows(rows)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for ax, table, xlabel in (
        (axes[0], "table5_safety_m", "safety distance (m)"),
        (axes[1], "table6_cruise_m", "cruise altitude (m)"),
    ):
        for fly_over, name in ((False, "without fly-over"), (True, "with fly-over")):
            pts = [(r[1], r[3]) for r in rows if r[0] == table and r[2] is fly_over]
            ax.plot(*zip(*pts, strict=True), marker="o", label=name)
        ax.set_xlabel(xlabel)
        ax.set_ylabel("total energy (Wh)")
        ax.legend()
    fig.suptitle("Tokyo Marunouchi, 5 customers + 5 stations (cf. the paper's Figs. 14-15)")
    fig.tight_layout()
    fig.savefig(args.out / "fig14_15_sensitivity.png", dpi=120)
    print(f"\nwrote {args.out / 'sensitivity.csv'}, {args.out / 'fig14_15_sensitivity.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
