"""End-to-end delivery planning on the real Tokyo Marunouchi buildings (../shared/data).

    python -m bench.tokyo_plan [--customers 50] [--stations 10] [--battery 1500] [--seed 0]

Customers, stations and the depot are random street-level points (outside every building's
safety zone) within --radius (default 600 m) of the extract's centre, each way. Prints the
time to build the obstacle index (done once per city in the service), the time of the whole
verified plan, and the plan's totals; then re-checks the battery limit at every stop from the
legs' own samples.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
import pyproj
import shapely
from shapely.geometry import shape

from core.airspace.obstacles import ObstacleIndex
from core.energy import path_energy_wh
from core.leg.planner import plan_leg
from core.model import Building, LegFailure, LegResult, PlanningParams, Vehicle
from core.routing import (
    ChargingStation,
    Customer,
    DeliveryJob,
    RoutingOptions,
    plan_deliveries,
)

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data"
CITY = DATA / "tokyo-marunouchi-buildings.geojson"


def load_buildings(path: Path) -> list[Building]:
    """Buildings in local metres (transverse Mercator about the extract's centre)."""
    features = json.loads(path.read_text())["features"]
    geoms = [shape(f["geometry"]) for f in features]
    lon, lat = shapely.centroid(shapely.union_all(shapely.envelope(geoms))).coords[0]
    to_local = pyproj.Transformer.from_crs(
        "EPSG:4326", f"+proj=tmerc +lat_0={lat} +lon_0={lon} +units=m", always_xy=True
    )
    buildings = []
    for feature, geom in zip(features, geoms, strict=True):
        height = feature["properties"].get("measuredHeight")
        if not height or height <= 0:
            continue
        local = shapely.make_valid(
            shapely.transform(
                geom, lambda xy: np.column_stack(to_local.transform(xy[:, 0], xy[:, 1]))
            )
        )
        polygons = [g for g in getattr(local, "geoms", [local]) if g.geom_type == "Polygon"]
        if polygons:
            footprint = polygons[0] if len(polygons) == 1 else shapely.MultiPolygon(polygons)
            if shapely.is_valid(footprint) and not footprint.is_empty:
                buildings.append(
                    Building(
                        footprint,
                        float(height),
                        feature["properties"].get("plateau_building_id", ""),
                    )
                )
    return buildings


def street_points(
    buildings: list[Building],
    count: int,
    clearance_m: float,
    radius_m: float,
    rng: np.random.Generator,
) -> list[tuple[float, float]]:
    """Random points farther than `clearance_m` from every footprint."""
    tree = shapely.STRtree([b.footprint for b in buildings])
    points: list[tuple[float, float]] = []
    while len(points) < count:
        x, y = rng.uniform(-radius_m, radius_m, 2)
        if not len(tree.query(shapely.Point(x, y), predicate="dwithin", distance=clearance_m)):
            points.append((float(x), float(y)))
    return points


def pick_depot(
    points: list[tuple[float, float]],
    index: ObstacleIndex,
    vehicle: Vehicle,
    params: PlanningParams,
) -> int:
    """The first point with legs to at least two of the next three: a random street point
    can sit in a courtyard no leg gets out of, which would leave every customer unserved."""
    for k, (x, y) in enumerate(points):
        others = [points[(k + i) % len(points)] for i in (1, 2, 3)]
        flown = sum(
            isinstance(plan_leg((x, y, 0.0), (ox, oy, 0.0), index, vehicle, params), LegResult)
            for ox, oy in others
        )
        if flown >= 2:
            return k
    raise SystemExit("no point to fly from: every candidate depot is boxed in")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--customers", type=int, default=50)
    parser.add_argument("--stations", type=int, default=10)
    parser.add_argument("--battery", type=float, default=1500.0, help="battery (Wh)")
    parser.add_argument("--budget", type=float, default=5.0, help="time budget (s)")
    parser.add_argument("--method", default="hybrid")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--radius",
        type=float,
        default=600.0,
        help="points within this many metres of the centre, each way",
    )
    parser.add_argument(
        "--ceiling",
        type=float,
        default=150.0,
        help="max altitude (m); the paper's real case uses 150",
    )
    parser.add_argument("--leg-budget", type=float, default=1.0, help="per leg (s)")
    args = parser.parse_args()
    if not CITY.exists():
        raise SystemExit(f"{CITY} is not there")
    vehicle = Vehicle(battery_wh=args.battery)
    params = PlanningParams(max_altitude_m=args.ceiling, time_budget_s=args.leg_budget)
    t0 = time.monotonic()
    buildings = load_buildings(CITY)
    index = ObstacleIndex(buildings)
    index.layer(params.safety_distance_m)
    _ = index.prisms
    t_index = time.monotonic() - t0
    rng = np.random.default_rng(args.seed)
    points = street_points(
        buildings,
        1 + args.customers + args.stations,
        params.safety_distance_m + 2.0,
        args.radius,
        rng,
    )
    depot = pick_depot(points, index, vehicle, params)
    points.insert(0, points.pop(depot))
    job = DeliveryJob(
        depot_x_m=points[0][0],
        depot_y_m=points[0][1],
        customers=tuple(
            Customer(f"c{i}", *points[1 + i], float(rng.uniform(0.2, 2.5)))
            for i in range(args.customers)
        ),
        stations=tuple(
            ChargingStation(f"s{i}", *points[1 + args.customers + i]) for i in range(args.stations)
        ),
    )
    options = RoutingOptions(method=args.method, time_budget_s=args.budget, seed=args.seed)
    calls: list[tuple[float, bool]] = []

    def timed_leg(*leg_args: Any) -> LegResult | LegFailure:
        began = time.monotonic()
        leg = plan_leg(*leg_args)
        calls.append((time.monotonic() - began, isinstance(leg, LegResult)))
        return leg

    t1, cpu = time.monotonic(), time.process_time()
    plan = plan_deliveries(job, index, vehicle, params, options, leg_planner=timed_leg)
    t_plan, cpu_plan = time.monotonic() - t1, time.process_time() - cpu
    payloads = {c.id: c.payload_kg for c in job.customers}
    worst = 0.0
    for trip in plan.trips:
        load = sum(payloads[s.id] for s in trip.stops if s.kind == "customer")
        used = 0.0
        for leg, stop in zip(trip.legs, trip.stops[1:], strict=True):
            used += path_energy_wh(leg.samples, vehicle, load)
            worst = max(worst, used)
            if stop.kind == "customer":
                load -= payloads[stop.id]
            else:
                used = 0.0
    legs = sum(len(t.legs) for t in plan.trips)
    print(f"buildings {len(buildings)}, index {t_index:.1f} s (once per city)")
    print(
        f"plan {t_plan:.2f} s ({cpu_plan:.2f} s CPU): {len(plan.trips)} trips, {legs} legs, "
        f"{plan.charging_stops} charging stops, {len(plan.unserved)} unserved "
        f"{sorted({u.reason for u in plan.unserved})}"
    )
    failed = [t for t, ok in calls if not ok]
    print(
        f"leg planner: {len(calls)} calls, {sum(t for t, _ in calls):.2f} s, of which "
        f"{len(failed)} failures taking {sum(failed):.2f} s"
    )
    print(
        f"energy {plan.total_energy_wh:.1f} Wh, distance {plan.total_distance_m:.0f} m, "
        f"duration {plan.total_duration_s:.0f} s; max energy since charge {worst:.1f} Wh "
        f"of {vehicle.battery_wh:g} -> {'OK' if worst <= vehicle.battery_wh + 1e-6 else 'BAD'}"
    )


if __name__ == "__main__":
    main()
