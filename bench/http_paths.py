"""POST /v1/paths over real HTTP on loopback in a city of E14's size (160 cylinders in a
2 km x 2 km map, `bench.scenarios.table3_instance("E14", seed)`), timed per request.

    python -m bench.http_paths [--requests 200] [--seed 1]

Starts uvicorn on a free loopback port with a fresh SQLite file, uploads the city (its local
metres placed around an arbitrary centre), waits for the obstacle index, then posts paths
between random ground points clear of every building, one at a time over one keep-alive
connection. Targets (issue 4): median <= 30 ms, p99 <= 100 ms.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from typing import Any

import httpx
import numpy as np
import shapely

from app.cities.projection import LocalProjection
from bench.scenarios import table3_instance
from bench.server import AUTH, serve
from core.model import Building

CENTER = (139.70, 35.69)
"""Where the synthetic city is placed (any land-sized spot works: it is projected back)."""


def to_geojson(
    buildings: tuple[Building, ...], offset_m: float, projection: LocalProjection
) -> dict[str, Any]:
    """Buildings in local metres (shifted by -offset_m) as a lon/lat FeatureCollection."""
    shifted = shapely.transform(
        np.array([b.footprint for b in buildings]), lambda xy: xy - offset_m
    )
    lonlat = projection.geometries_to_wgs84(shifted)
    return {
        "type": "FeatureCollection",
        "features": [
            {
                "type": "Feature",
                "id": b.id,
                "properties": {"height": b.height_m},
                "geometry": shapely.geometry.mapping(geometry),
            }
            for b, geometry in zip(buildings, lonlat, strict=True)
        ],
    }


def free_pairs(
    buildings: tuple[Building, ...],
    size_m: float,
    count: int,
    seed: int,
    clearance_m: float = 10.0,
    min_length_m: float = 500.0,
) -> list[tuple[np.ndarray, np.ndarray]]:
    """`count` (start, goal) ground points in local metres, each `clearance_m` from every
    footprint and at least `min_length_m` apart."""
    rng = np.random.default_rng(seed)
    tree = shapely.STRtree([b.footprint for b in buildings])
    pairs: list[tuple[np.ndarray, np.ndarray]] = []

    def free_point() -> np.ndarray:
        while True:
            point = rng.uniform(20.0, size_m - 20.0, size=2)
            if not len(tree.query(shapely.Point(point), predicate="dwithin", distance=clearance_m)):
                return point

    while len(pairs) < count:
        start, goal = free_point(), free_point()
        if np.linalg.norm(goal - start) >= min_length_m:
            pairs.append((start, goal))
    return pairs


def percentile(values: list[float], q: float) -> float:
    return float(np.percentile(np.asarray(values), q))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.http_paths")
    parser.add_argument("--requests", type=int, default=200)
    parser.add_argument("--warmup", type=int, default=5)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args(argv)
    scenario = table3_instance("E14", args.seed)
    projection = LocalProjection(*CENTER)
    offset = scenario.size_m / 2
    document = to_geojson(scenario.buildings, offset, projection)
    pairs = free_pairs(scenario.buildings, scenario.size_m, args.requests + args.warmup, args.seed)

    def position(point: np.ndarray) -> list[float]:
        lon, lat = projection.to_wgs84(np.array([point[0] - offset]), np.array([point[1] - offset]))
        return [float(lon[0]), float(lat[0])]

    with (
        tempfile.TemporaryDirectory() as scratch,
        serve({"PLANNER_DATABASE_URL": f"sqlite:///{scratch}/bench.db"}) as url,
        httpx.Client(base_url=url, timeout=60, headers=AUTH) as http,
    ):
        city_id = http.post("/v1/cities", json={"name": "E14", "center": list(CENTER)}).json()["id"]
        http.put(f"/v1/cities/{city_id}/buildings", json=document).raise_for_status()
        vehicle_id = http.post("/v1/vehicles", json={}).json()["id"]
        latencies: list[float] = []
        statuses: dict[int, int] = {}
        for number, (start, goal) in enumerate(pairs):
            body = {
                "city_id": city_id,
                "vehicle_id": vehicle_id,
                "start": position(start),
                "goal": position(goal),
                "payload_kg": 2.0,
            }
            began = time.perf_counter()
            response = http.post("/v1/paths", json=body)
            elapsed = time.perf_counter() - began
            if number < args.warmup:
                continue
            latencies.append(elapsed * 1000)
            statuses[response.status_code] = statuses.get(response.status_code, 0) + 1
    print(
        f"POST /v1/paths, E14 (160 cylinders, 2 km x 2 km, seed {args.seed}), "
        f"{len(latencies)} requests after {args.warmup} warm-up"
    )
    print(f"statuses: {dict(sorted(statuses.items()))}")
    print(
        f"median {statistics.median(latencies):.1f} ms, p90 {percentile(latencies, 90):.1f} "
        f"ms, p99 {percentile(latencies, 99):.1f} ms, max {max(latencies):.1f} ms "
        "(targets: median <= 30 ms, p99 <= 100 ms)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
