"""Upload of the 23,375 Tokyo buildings (tokyo-chiyoda-chuo-minato-buildings.geojson) over
HTTP on SQLite and on PostgreSQL, and the first plan in the city after the upload.

    python -m bench.upload [--postgres-url postgresql+psycopg://postgres@127.0.0.1:5432/test]

PostgreSQL runs when --postgres-url or PLANNER_TEST_POSTGRES_URL is given, in a scratch schema
dropped afterwards. Targets (issue 4): upload <= 20 s on each; first plan <= 2 s. The upload
starts building the version's obstacle index in the background; a plan that arrives before it
is ready waits up to PLANNER_INDEX_WAIT_S, then gets 503 city_index_building with Retry-After,
and this script retries, reporting how long the first plan really took.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import shapely
from shapely.geometry import shape
from sqlalchemy import create_engine, text

from app.cities.projection import LocalProjection
from bench.server import AUTH, serve

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"
TOKYO = DATA / "tokyo-chiyoda-chuo-minato-buildings.geojson"
UPLOAD_PARAMS: dict[str, str | int] = {
    "height_property": "measuredHeight",
    "default_height_m": 10,
    "id_property": "plateau_building_id",
}


def free_points(
    document: dict[str, Any],
    count: int,
    seed: int,
    radius_m: float = 800.0,
    clearance_m: float = 15.0,
) -> list[list[float]]:
    """`count` ground points ([lon, lat]) within `radius_m` of the bounding box centre (the
    city centre the upload fixes), each `clearance_m` from every building."""
    geometries = np.array([shape(f["geometry"]) for f in document["features"]])
    min_lon, min_lat, max_lon, max_lat = shapely.total_bounds(geometries)
    projection = LocalProjection((min_lon + max_lon) / 2, (min_lat + max_lat) / 2)
    tree = shapely.STRtree(projection.geometries_to_local(geometries))
    rng = np.random.default_rng(seed)
    points: list[list[float]] = []
    while len(points) < count:
        x, y = rng.uniform(-radius_m, radius_m, size=2)
        if not len(tree.query(shapely.Point(x, y), predicate="dwithin", distance=clearance_m)):
            lon, lat = projection.to_wgs84(np.array([x]), np.array([y]))
            points.append([float(lon[0]), float(lat[0])])
    return points


def run(label: str, environment: dict[str, str], body: bytes, points: list[list[float]]) -> None:
    with serve(environment) as url, httpx.Client(base_url=url, timeout=600, headers=AUTH) as http:
        city_id = http.post("/v1/cities", json={"name": "Tokyo"}).json()["id"]
        began = time.perf_counter()
        response = http.put(
            f"/v1/cities/{city_id}/buildings",
            params=UPLOAD_PARAMS,
            content=body,
            headers={"content-type": "application/geo+json"},
        )
        upload_s = time.perf_counter() - began
        response.raise_for_status()
        vehicle_id = http.post("/v1/vehicles", json={}).json()["id"]
        job = {
            "city_id": city_id,
            "vehicle_id": vehicle_id,
            "depot": points[0],
            "deliveries": [
                {"id": f"c{i}", "location": point, "payload_kg": 1.0}
                for i, point in enumerate(points[1:])
            ],
        }
        began = time.perf_counter()
        first = http.post("/v1/plans", json=job)
        first_s = time.perf_counter() - began
        refusals = 0
        while first.status_code == 503:
            refusals += 1
            time.sleep(float(first.headers.get("retry-after", "1")))
            first = http.post("/v1/plans", json=job)
        served_s = time.perf_counter() - began
        began = time.perf_counter()
        again = http.post("/v1/plans", json=job)
        again_s = time.perf_counter() - began
    print(
        f"{label}: upload of {response.json()['building_count']} buildings {upload_s:.1f} s "
        f"(target <= 20 s); first plan request answered in {first_s:.1f} s "
        f"(target <= 2 s); {refusals} x 503 city_index_building before the first plan "
        f"({first.status_code} {first.json().get('status')}) {served_s:.1f} s after the "
        f"upload; next plan {again_s:.1f} s (HTTP {again.status_code})"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.upload")
    parser.add_argument("--postgres-url", default=os.environ.get("PLANNER_TEST_POSTGRES_URL"))
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--deliveries", type=int, default=3)
    args = parser.parse_args(argv)
    if not TOKYO.exists():
        print(f"{TOKYO} is absent; nothing to measure")
        return 0
    body = TOKYO.read_bytes()
    points = free_points(json.loads(body), args.deliveries + 1, args.seed)
    with tempfile.TemporaryDirectory() as scratch:
        run("SQLite", {"PLANNER_DATABASE_URL": f"sqlite:///{scratch}/bench.db"}, body, points)
    if args.postgres_url:
        schema = f"bench_upload_{os.getpid()}"
        admin = create_engine(args.postgres_url)
        with admin.begin() as connection:
            connection.execute(text(f'CREATE SCHEMA "{schema}"'))
        try:
            run(
                "PostgreSQL",
                {"PLANNER_DATABASE_URL": args.postgres_url, "PLANNER_DATABASE_SCHEMA": schema},
                body,
                points,
            )
        finally:
            with admin.begin() as connection:
                connection.execute(text(f'DROP SCHEMA "{schema}" CASCADE'))
            admin.dispose()
    return 0


if __name__ == "__main__":
    sys.exit(main())
