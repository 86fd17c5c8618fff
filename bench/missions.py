"""Mission thinning on real cities: waypoint counts and deviation of delivery plans.

    python -m bench.missions [--customers 12] [--seed 0] [--acceptance 2] [--deviation 5]

Plans a delivery job in Tokyo Marunouchi (PLATEAU, `measuredHeight`) and in Helsinki
(OpenStreetMap, `height_est_m`) from ../shared/data, as bench/tokyo_plan.py builds one (random
street points outside every safety zone, a depot that reaches its neighbours), then turns each
trip into a mission (core.mission) and prints, per city: planned samples, mission items and
waypoints per trip, waypoints per 100 m of straight flight, the largest deviation from the
planned path, the least verified clearance and the thinning time (median per trip).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import numpy as np
import pyproj
import shapely
from shapely.geometry import shape

from bench.tokyo_plan import pick_depot, street_points
from core.airspace.obstacles import ObstacleIndex
from core.mission.items import MissionOptions, MissionStop, MissionStopKind, build_mission
from core.mission.thinning import ThinningOptions
from core.model import Building, PlanningParams, Vehicle
from core.routing import Customer, DeliveryJob, RoutingOptions, plan_deliveries

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data"
CITIES = {
    "Tokyo Marunouchi": (DATA / "tokyo-marunouchi-buildings.geojson", "measuredHeight", 600.0),
    "Helsinki": (DATA / "helsinki-buildings.geojson", "height_est_m", 450.0),
}


def load(path: Path, height_property: str) -> list[Building]:
    """Buildings with a height in local metres (transverse Mercator about the extract)."""
    features = json.loads(path.read_text())["features"]
    geometries = [shape(f["geometry"]) for f in features]
    lon, lat = shapely.centroid(shapely.union_all(shapely.envelope(geometries))).coords[0]
    forward = pyproj.Transformer.from_crs(
        "EPSG:4326", f"+proj=tmerc +lat_0={lat} +lon_0={lon} +units=m", always_xy=True
    )
    buildings = []
    for k, (feature, geometry) in enumerate(zip(features, geometries, strict=True)):
        height = (feature.get("properties") or {}).get(height_property)
        if not isinstance(height, int | float) or height <= 0:
            continue
        local = shapely.make_valid(
            shapely.transform(geometry, lambda xy: np.column_stack(forward.transform(*xy.T)))
        )
        polygons = [g for g in getattr(local, "geoms", [local]) if g.geom_type == "Polygon"]
        if polygons:
            footprint = polygons[0] if len(polygons) == 1 else shapely.MultiPolygon(polygons)
            if shapely.is_valid(footprint) and not footprint.is_empty:
                buildings.append(Building(footprint, float(height), str(k)))
    return buildings


def run_city(name: str, args: argparse.Namespace) -> None:
    path, height_property, radius = CITIES[name]
    if not path.exists():
        print(f"{name}: {path} is not there, skipped")
        return
    buildings = load(path, height_property)
    index = ObstacleIndex(buildings)
    vehicle = Vehicle()
    params = PlanningParams(max_altitude_m=150.0, time_budget_s=1.0)
    rng = np.random.default_rng(args.seed)
    points = street_points(
        buildings, 1 + args.customers, params.safety_distance_m + 2.0, radius, rng
    )
    points.insert(0, points.pop(pick_depot(points, index, vehicle, params)))
    job = DeliveryJob(
        points[0][0],
        points[0][1],
        tuple(
            Customer(f"c{i}", *points[1 + i], float(rng.uniform(0.2, 2.5)))
            for i in range(args.customers)
        ),
    )
    plan = plan_deliveries(job, index, vehicle, params, RoutingOptions(time_budget_s=30.0))
    options = MissionOptions(thinning=ThinningOptions(args.acceptance, args.deviation))
    print(
        f"{name}: {len(buildings)} buildings, {len(plan.trips)} trips, "
        f"{sum(len(t.legs) for t in plan.trips)} legs, {len(plan.unserved)} unserved; "
        f"acceptance radius {args.acceptance:g} m, max deviation {args.deviation:g} m"
    )
    times, per_100m, deviations, clearances, items = [], [], [], [], []
    for number, trip in enumerate(plan.trips):
        stops = [
            MissionStop(MissionStopKind(s.kind.replace("station", "charging_station")), s.id)
            for s in trip.stops
        ]
        began = time.perf_counter()
        mission = build_mission(
            [leg.samples for leg in trip.legs], stops, index.prisms, vehicle, params, options
        )
        times.append(time.perf_counter() - began)
        samples = sum(len(leg.samples) for leg in trip.legs)
        rate = 100.0 * mission.waypoint_count / mission.length_m
        per_100m.append(rate)
        deviations.append(mission.max_deviation_m)
        clearances.append(mission.min_clearance_m)
        items.append(len(mission.items))
        print(
            f"  trip {number}: {len(trip.stops) - 2} customers, {samples} planned samples -> "
            f"{len(mission.items)} items, {mission.waypoint_count} waypoints over "
            f"{mission.length_m:.0f} m ({rate:.2f} per 100 m), max deviation "
            f"{mission.max_deviation_m:.2f} m, least clearance {mission.min_clearance_m:.2f} m, "
            f"{times[-1] * 1000:.0f} ms"
        )
    if times:
        print(
            f"  median items per trip {statistics.median(items):.0f} (max {max(items)}), "
            f"median waypoints per 100 m {statistics.median(per_100m):.2f} "
            f"(max {max(per_100m):.2f}), max deviation {max(deviations):.2f} m, least "
            f"clearance {min(clearances):.2f} m (safety {params.safety_distance_m:g} m), "
            f"thinning median {statistics.median(times) * 1000:.0f} ms per trip"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--customers", type=int, default=12)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--acceptance", type=float, default=2.0, help="acceptance radius (m)")
    parser.add_argument("--deviation", type=float, default=5.0, help="max deviation (m)")
    args = parser.parse_args()
    for name in CITIES:
        run_city(name, args)


if __name__ == "__main__":
    main()
